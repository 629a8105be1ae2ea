from __future__ import annotations

import json

import pytest

from cli.main import main
from logs.reader import open_session
from tests.logs.conftest import record_small_session
from tests.logs.make_golden import GOLDEN


def test_info_text_and_json(capsys):
    assert main(["logs", "info", str(GOLDEN)]) == 0
    out = capsys.readouterr().out
    assert "complete" in out and "foxglove.SceneUpdate" in out and "dcl-sparse, baseline" in out
    assert "robots     16" in out and "duration   6.000 s" in out
    assert main(["logs", "info", str(GOLDEN), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["channels"]["/ranges"]["messages"] == 3240
    assert doc["robots"] == list(range(1, 17)) and doc["duration_s"] == pytest.approx(6.0)


def test_recover_a_cut_file(tmp_path, capsys):
    src = tmp_path / "s.mcap"
    record_small_session(src, frames=300)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    out = tmp_path / "out.mcap"
    assert main(["logs", "recover", str(cut), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "source was cut" in text and "/ranges" in text
    n = int(text.split()[1])
    assert n == sum(1 for _ in open_session(out).messages()) and n > 0
    assert main(["logs", "info", str(cut)]) == 0
    assert "CUT" in capsys.readouterr().out


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "argv_of",
    [
        lambda d: ["logs", "info", str(_write(d / "e.mcap", b""))],
        lambda d: ["logs", "info", str(_write(d / "t.mcap", b"plain text, not a log"))],
        lambda d: ["logs", "info", str(d / "missing.mcap")],
        lambda d: [
            "logs",
            "recover",
            str(_write(d / "t.mcap", b"\x00" * 100)),
            "-o",
            str(d / "o.mcap"),
        ],
        lambda d: ["logs", "recover", str(GOLDEN), "-o", str(GOLDEN)],
    ],
)
def test_bad_files_are_one_clear_line(argv_of, tmp_path, capsys):
    assert main(argv_of(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dcl-gcs logs: error:"), err
