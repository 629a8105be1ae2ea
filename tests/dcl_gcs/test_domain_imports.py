"""The rooms import only what they may (DESIGN: the house rules).

- The domain (`dcl_gcs/`, not `dcl_gcs/app/`) imports no I/O library.
- The experiments (`experiments/`) import the domain, numpy, scipy, dask/distributed,
  matplotlib and tqdm, never bridges/, logs/, api/ or the composition root (`dcl_gcs.app`);
  dask and matplotlib only inside the functions that use them, so importing it stays cheap.
- No installed package imports the dev tooling (`campaign/`, `benchmarks/`, `tests/`).
- No room imports upward: the domain imports no other room, no room but the composition
  root's own imports `dcl_gcs.app`, and only the dev tooling imports the command line (`cli/`,
  the top of the house: it parses arguments into the composition root's configs).
"""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import dcl_gcs
import experiments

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
EXPERIMENTS_MAY_IMPORT = {
    "numpy",
    "scipy",
    "dask",
    "distributed",
    "matplotlib",
    "tqdm",
    "dcl_gcs",
    "experiments",
}
HEAVY = ("matplotlib", "dask", "distributed", "tqdm")
DEV_TOOLING = ("campaign", "benchmarks", "tests")


def _loaded_by(mods: list[str], roots: tuple[str, ...]) -> str:
    """Import every module in a fresh interpreter; the sorted loaded modules under roots."""
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module(m)\n"
        f"print(sorted(n for n in sys.modules if n.split('.')[0] in {roots!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.strip()


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, those inside functions included."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
    return out


def test_domain_modules_import_no_io_library():
    mods = [
        m.name
        for m in pkgutil.walk_packages(dcl_gcs.__path__, "dcl_gcs.")
        if not m.name.startswith("dcl_gcs.app")
    ]
    assert "dcl_gcs.engine" in mods
    assert _loaded_by(mods, FORBIDDEN) == "[]"


def test_experiments_import_only_the_domain_and_their_tools():
    files = sorted(Path(experiments.__path__[0]).glob("*.py"))
    assert len(files) > 5
    bad = []
    for path in files:
        for line, name in _imports(path):
            top = name.split(".")[0]
            allowed = top in sys.stdlib_module_names or top in EXPERIMENTS_MAY_IMPORT
            if not allowed or name.startswith("dcl_gcs.app"):
                bad.append(f"{path.name}:{line} imports {name}")
    assert bad == []


def test_importing_the_experiments_loads_no_plotting_or_dask():
    mods = [m.name for m in pkgutil.walk_packages(experiments.__path__, "experiments.")]
    assert "experiments.pipeline" in mods
    assert _loaded_by(mods, HEAVY) == "[]"


def test_no_installed_package_imports_the_dev_tooling():
    root = Path(dcl_gcs.__path__[0]).parent
    bad = []
    for package in ("dcl_gcs", "bridges", "logs", "api", "experiments", "cli"):
        for path in sorted((root / package).rglob("*.py")):
            for line, name in _imports(path):
                if name.split(".")[0] in DEV_TOOLING:
                    bad.append(f"{path.relative_to(root)}:{line} imports {name}")
    assert bad == []


def test_the_method_registry_and_the_engine_import_without_scipy():
    """`dcl-gcs --help` builds every parser: the registry must not pull in scipy."""
    code = (
        "import sys\n"
        "import dcl_gcs.methods, dcl_gcs.engine, cli.options\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


ROOMS_BELOW_APP = ("bridges", "logs", "api", "experiments")


def test_no_room_imports_upward() -> None:
    """The domain imports none of the rooms (type-only imports included); bridges/, logs/,
    api/ and experiments/ import the domain, never the composition root (`dcl_gcs.app`)."""
    root = Path(dcl_gcs.__path__[0]).parent
    bad = []
    domain = [
        p
        for p in sorted((root / "dcl_gcs").rglob("*.py"))
        if p.relative_to(root / "dcl_gcs").parts[0] != "app"
    ]
    assert any(p.name == "engine.py" for p in domain)
    for path in domain:
        for line, name in _imports(path):
            if name.split(".")[0] in ROOMS_BELOW_APP or name.startswith("dcl_gcs.app"):
                bad.append(f"{path.relative_to(root)}:{line} imports {name}")
    for package in ROOMS_BELOW_APP:
        for path in sorted((root / package).rglob("*.py")):
            for line, name in _imports(path):
                if name.startswith("dcl_gcs.app"):
                    bad.append(f"{path.relative_to(root)}:{line} imports {name}")
    assert bad == []


def test_only_the_dev_tooling_imports_the_command_line() -> None:
    root = Path(dcl_gcs.__path__[0]).parent
    bad = []
    for package in ("dcl_gcs", *ROOMS_BELOW_APP):
        for path in sorted((root / package).rglob("*.py")):
            for line, name in _imports(path):
                if name.split(".")[0] == "cli":
                    bad.append(f"{path.relative_to(root)}:{line} imports {name}")
    assert bad == []
