"""Token loading: a literal, or the first line of a file; unreadable or empty files are errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from api.auth import load_token
from dcl_gcs.errors import ConfigError


def test_literal_and_none() -> None:
    assert load_token("abc") == "abc"
    assert load_token("") is None
    assert load_token() is None


def test_file_first_line(tmp_path: Path) -> None:
    p = tmp_path / "token.txt"
    p.write_text("  s3cret  \nsecond line\n")
    assert load_token("ignored", p) == "s3cret"


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read token file"):
        load_token(file=tmp_path / "absent")
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(ConfigError, match="is empty"):
        load_token(file=tmp_path / "empty")
