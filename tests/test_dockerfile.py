"""No Docker engine runs here: check the Dockerfile names what the service really uses."""

import re
import shlex
from pathlib import Path

from cli.main import build_parser
from dcl_gcs.app.config import DEFAULT_HTTP_PORT, DEFAULT_LINK, DEFAULT_MAVLINK_PORT

DOCKERFILE = Path(__file__).resolve().parents[1] / "Dockerfile"


def instructions() -> dict[str, list[str]]:
    text = DOCKERFILE.read_text().replace("\\\n", " ")
    out: dict[str, list[str]] = {}
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            word, _, rest = line.strip().partition(" ")
            out.setdefault(word.upper(), []).append(rest.strip())
    return out


def test_exposes_the_ports_the_service_uses():
    ports = " ".join(instructions()["EXPOSE"]).split()
    assert str(DEFAULT_HTTP_PORT) in ports and f"{DEFAULT_MAVLINK_PORT}/udp" in ports
    assert DEFAULT_LINK.endswith(f":{DEFAULT_MAVLINK_PORT}")


def test_runs_dcl_gcs_serve_with_options_the_cli_accepts():
    cmd = instructions()["CMD"][-1]
    argv = [a.strip('"') for a in re.findall(r'"[^"]*"', cmd)]
    assert argv[:2] == ["dcl-gcs", "serve"]
    args = build_parser().parse_args(argv[1:])
    assert args.port == DEFAULT_HTTP_PORT and args.links == [
        f"udpin:0.0.0.0:{DEFAULT_MAVLINK_PORT}"
    ]


def test_slim_base_non_root_user_and_healthcheck_on_the_health_route():
    ins = instructions()
    assert ins["FROM"][0].startswith("python:3.11-slim")
    assert ins["USER"] and ins["USER"][-1] != "root"
    health = " ".join(ins["HEALTHCHECK"])
    assert f"127.0.0.1:{DEFAULT_HTTP_PORT}/api/v1/health" in health
    assert any("pip install" in r for r in ins["RUN"])
    assert shlex.split(ins["COPY"][0])[0] == "pyproject.toml"


def _image_config(env: dict[str, str]):
    from cli.serve import config_from

    cmd = instructions()["CMD"][-1]
    argv = [a.strip('"') for a in re.findall(r'"[^"]*"', cmd)]
    args = build_parser().parse_args(argv[1:])
    import os
    from unittest import mock

    with mock.patch.dict(os.environ, env, clear=True):
        return config_from(args)


def test_the_image_guards_reads_it_serves_beyond_loopback():
    import pytest

    from dcl_gcs.errors import ConfigError

    cfg = _image_config({})
    assert cfg.reads_need_token
    with pytest.raises(ConfigError, match="reads need an API token"):
        cfg.check_exposure(None)
    _image_config({"DCL_GCS_TOKEN": "t"}).check_exposure("t")  # starts with a token
    opened = _image_config({"DCL_GCS_OPEN_READS": "1"})
    assert not opened.reads_need_token  # or the operator says reads are open
