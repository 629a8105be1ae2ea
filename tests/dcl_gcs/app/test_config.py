"""ServiceConfig layering: defaults < TOML < DCL_GCS_* environment < flags, with clear errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cli.main import main
from dcl_gcs.app.config import ServiceConfig, from_env, from_toml, load_config
from dcl_gcs.errors import ConfigError

GOOD_TOML = """
[service]
links = ["udpin:0.0.0.0:14560", "tcpin:0.0.0.0:5760"]
port = 9001
tick_hz = 20.0
method = "central"
record = false
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "gcs.toml"
    p.write_text(text)
    return p


def test_defaults_need_no_file_env_or_flags() -> None:
    cfg = load_config(None, {}, {})
    assert cfg == ServiceConfig()
    assert cfg.port == 8000 and cfg.method == "dcl-sparse" and cfg.record is True


def test_toml_sets_values(tmp_path: Path) -> None:
    cfg = load_config(str(write(tmp_path, GOOD_TOML)), {}, {})
    assert cfg.links == ("udpin:0.0.0.0:14560", "tcpin:0.0.0.0:5760")
    assert (cfg.port, cfg.tick_hz, cfg.method, cfg.record) == (9001, 20.0, "central", False)


def test_a_top_level_table_works_too(tmp_path: Path) -> None:
    assert load_config(str(write(tmp_path, "port = 9002\n")), {}, {}).port == 9002


def test_env_beats_toml_and_flags_beat_env(tmp_path: Path) -> None:
    path = str(write(tmp_path, GOOD_TOML))
    env = {"DCL_GCS_PORT": "9100", "DCL_GCS_LINKS": "udpin:0.0.0.0:1, udpin:0.0.0.0:2"}
    cfg = load_config(path, env, {})
    assert cfg.port == 9100 and cfg.links == ("udpin:0.0.0.0:1", "udpin:0.0.0.0:2")
    assert cfg.tick_hz == 20.0  # from the file, untouched by env
    cfg = load_config(path, env, {"port": 9200, "tick_hz": None, "record": True})
    assert cfg.port == 9200 and cfg.tick_hz == 20.0 and cfg.record is True


@pytest.mark.parametrize(
    ("text", "value"),
    [("1", True), ("true", True), ("Yes", True), ("on", True), ("0", False), ("off", False)],
)
def test_env_booleans(text: str, value: bool) -> None:
    assert from_env({"DCL_GCS_RECORD": text})["record"] is value


def test_secrets_stay_out_of_public() -> None:
    cfg = ServiceConfig(token="s3cret")
    assert "s3cret" not in repr(cfg)
    assert cfg.public()["token"] == "***"
    assert ServiceConfig().public()["token"] is None


@pytest.mark.parametrize(
    ("env", "message"),
    [
        ({"DCL_GCS_PORT": "eighty"}, "DCL_GCS_PORT: port has an invalid value 'eighty'"),
        ({"DCL_GCS_RECORD": "maybe"}, "DCL_GCS_RECORD: record has an invalid value"),
        ({"DCL_GCS_TICK_HZ": "fast"}, "DCL_GCS_TICK_HZ: tick_hz has an invalid value"),
    ],
)
def test_bad_env_values_name_the_variable(env: dict[str, str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(None, env, {})


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[service]\nport = 1.5\n", "port has an invalid value 1.5"),
        ("[service]\nport = true\n", "port has an invalid value True"),
        ("[service]\ntick_hz = false\n", "tick_hz has an invalid value False"),
        ("[service]\nportt = 1\n", "unknown setting"),
        ("service = 3\n", r"\[service\] must be a table"),
        ("[service]\nport = 70000\n", "HTTP port must be in 0..65535"),
        ("[service]\ntick_hz = 0\n", "tick rate must be in"),
        ("[service]\nlinks = []\n", "at least one MAVLink link"),
        ("[service]\nmethod = 'nope'\n", "nope"),
        ("[service\nport = 1\n", "not valid TOML"),
    ],
)
def test_bad_toml_raises_one_config_error(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(str(write(tmp_path, text)), {}, {})


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        from_toml(tmp_path / "absent.toml")


def test_malformed_toml_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "[service\nport = = 3\n")
    assert main(["serve", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("dcl-gcs serve: error: ") and "not valid TOML" in err[0]


def test_malformed_toml_from_the_real_command(tmp_path: Path) -> None:
    path = write(tmp_path, "port = [\n")
    exe = Path(sys.executable).with_name("dcl-gcs")
    r = subprocess.run(
        [str(exe), "serve", "--config", str(path)], capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "not valid TOML" in lines[0] and "Traceback" not in r.stderr


def test_downlink_frame_and_forward_settings_are_checked():
    from dcl_gcs.app.config import ServiceConfig as _Config
    from dcl_gcs.errors import ConfigError as _ConfigError

    cfg = _Config(anchors=("1:0,0", "2:3,4"), origin="47.5,8.25,400", forward=("udpout:h:1",))
    assert cfg.geo_origin() == (47.5, 8.25, 400.0)
    assert [a.robot_id for a in cfg.frame_spec().anchors] == [1, 2]
    assert cfg.public()["anchors"] == ["1:0,0", "2:3,4"]
    bad = (
        {"anchors": ("1:0,0",)},
        {"anchors": ("1:0",)},
        {"origin": "95,0"},
        {"origin": "x"},
        {"downlink_hz": 51.0},
        {"downlink_message": "pose"},
        {"heartbeat_type": "uav"},
        {"foxglove_port": 70000},
        {"forward_positions": True},
    )
    for kwargs in bad:
        with pytest.raises(_ConfigError):
            _Config(**kwargs)
