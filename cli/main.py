"""`dcl-gcs`: one entry point, one module per command (each exposes `add_parser` and `run`).

A known error (DclError) prints one line and exits 2; anything else keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

# The engine's linear algebra is small (tens to hundreds of unknowns): a second BLAS thread
# only fights the event loop and the other core for it. A 50 x 50 eigh took 16 ms with two
# OpenBLAS threads on a busy 2-core machine and 0.2 ms with one. Set before numpy loads;
# the user's own setting wins, and Dask workers inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from dcl_gcs import __version__
from dcl_gcs.errors import DclError

# each command is the module of its name under cli/ (imported lazily: `--help` stays instant)
COMMANDS = (
    "demo",
    "serve",
    "emulate",
    "simulate",
    "replay",
    "logs",
    "analyze",
    "sweep",
    "campaign",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dcl-gcs",
        description="Range-only swarm localization ground station (DCL-Sparse and friends).",
        epilog="Run `dcl-gcs COMMAND --help` for a command's options and examples.",
    )
    parser.add_argument("--version", action="version", version=f"dcl-gcs {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"cli.{name}").add_parser(sub, name)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args.run(args) or 0)
    except DclError as exc:
        print(f"dcl-gcs {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
