"""The domain's exception tree.

DclError                 root: every known, user-facing error of dcl-gcs
├── ConfigError          a parameter or input file is invalid (bad gain, bad CSV, ...)
├── DivergenceError      a solver run left the finite range; the message says which knob to turn
└── UnknownRobotError    an event names a robot the engine does not know

The CLI prints a known error as one line and exits 2; the API turns it into a 4xx.
"""


class DclError(Exception):
    """Root of every known dcl-gcs error."""


class ConfigError(DclError, ValueError):
    """An invalid parameter, option or input file."""


class DivergenceError(DclError, ArithmeticError):
    """A solver run diverged (non-finite or exploding estimates)."""


class UnknownRobotError(DclError, KeyError):
    """An event refers to a robot the engine does not know."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else "unknown robot"
