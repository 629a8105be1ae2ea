"""`python -m campaign [--long] [--only CASES] [--out FILE.md] [--json FILE]` from a source
checkout: the same as `dcl-gcs campaign` (its options, its one-line errors, its exit codes)."""

import sys

from cli.main import main

sys.exit(main(["campaign", *sys.argv[1:]]))
