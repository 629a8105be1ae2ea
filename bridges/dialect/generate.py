"""Regenerate the dialect's Python module with pymavlink's mavgen.

python -m bridges.dialect.generate            # rewrites bridges/dialect/generated/dcl.py
"""

from __future__ import annotations

import sys
from pathlib import Path

DIALECT_DIR = Path(__file__).resolve().parent
DIALECT_XML = DIALECT_DIR / "dcl.xml"
GENERATED = DIALECT_DIR / "generated" / "dcl.py"


def generate(xml: Path = DIALECT_XML, out: Path = GENERATED) -> Path:
    """Run mavgen (MAVLink 2, Python 3) on `xml`, writing `out`; returns `out`.

    The included common.xml, standard.xml and minimal.xml must sit beside `xml`.
    """
    from pymavlink.generator import mavgen

    out.parent.mkdir(parents=True, exist_ok=True)
    opts = mavgen.Opts(
        output=str(out.with_suffix("")),
        wire_protocol="2.0",
        language="Python3",
        validate=True,
    )
    if not mavgen.mavgen(opts, [str(xml)]):
        raise RuntimeError(f"mavgen failed on {xml}")
    return out


if __name__ == "__main__":
    print(generate(), file=sys.stderr)
