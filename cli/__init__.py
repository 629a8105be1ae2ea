"""The command line: `dcl-gcs` and its commands. Each module parses its arguments into the
config the composition root (`dcl_gcs.app`) takes, runs it, and prints what it found."""
