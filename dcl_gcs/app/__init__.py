"""The composition root: the CLI and the service wiring. Only this package imports the
I/O rooms (`bridges`, `logs`, `api`) and plotting."""
