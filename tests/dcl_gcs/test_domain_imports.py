"""The domain imports no I/O library (DESIGN: the house rules)."""

import pkgutil
import subprocess
import sys

import dcl_gcs

FORBIDDEN = (
    "pymavlink",
    "mcap",
    "fastapi",
    "uvicorn",
    "starlette",
    "matplotlib",
    "dask",
    "distributed",
    "websockets",
)


def test_domain_modules_import_no_io_library():
    mods = [
        m.name
        for m in pkgutil.walk_packages(dcl_gcs.__path__, "dcl_gcs.")
        if not m.name.startswith("dcl_gcs.app")
    ]
    assert "dcl_gcs.engine" in mods
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module(m)\n"
        f"print(sorted(n for n in sys.modules if n.split('.')[0] in {FORBIDDEN!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_method_registry_and_the_engine_import_without_scipy():
    """`dcl-gcs --help` builds every parser: the registry must not pull in scipy."""
    code = (
        "import sys\n"
        "import dcl_gcs.methods, dcl_gcs.engine, dcl_gcs.app.options\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
