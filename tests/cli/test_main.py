"""`dcl-gcs --help` builds every command's parser and nothing heavy (it must stay instant)."""

import subprocess
import sys

HEAVY = ("scipy", "fastapi", "uvicorn", "mcap", "pymavlink", "matplotlib", "dask", "tqdm")


def test_building_the_parser_loads_no_heavy_library():
    code = (
        "import sys\n"
        "from cli.main import build_parser\n"
        "build_parser()\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
