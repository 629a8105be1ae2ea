"""The cases of the campaign, found where they are written.

A case is a function `Sizes -> Row` marked `@case("GROUP")` in any module of this package;
its name (what `--only` takes) is the function's. `cases()` imports every module of the
package and collects them, in the order the campaign runs them: by group (GROUPS), then by
module name and place in the module.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

from campaign.report import Row
from campaign.sizes import Sizes
from dcl_gcs.errors import ConfigError

GROUPS = ("load", "faults", "bad_input", "attacks")


@dataclass(frozen=True)
class Case:
    """One case of the campaign: calling it runs it."""

    group: str
    run: Callable[[Sizes], Row]

    @property
    def name(self) -> str:
        return self.run.__name__

    def __call__(self, sizes: Sizes) -> Row:
        return self.run(sizes)


def case(group: str) -> Callable[[Callable[[Sizes], Row]], Case]:
    """Mark a function `Sizes -> Row` as a case of `group` (one of GROUPS)."""
    if group not in GROUPS:
        raise ConfigError(f"unknown campaign group {group!r}; groups: {', '.join(GROUPS)}")
    return lambda run: Case(group, run)


def cases() -> dict[str, Case]:
    """Case name -> Case, every case of the package, in the order the campaign runs them."""
    import campaign

    found: list[tuple[int, str, int, Case]] = []
    for info in pkgutil.iter_modules(campaign.__path__):
        if info.name == "__main__":
            continue  # running it would start the campaign
        module = importlib.import_module(f"campaign.{info.name}")
        found.extend(
            (GROUPS.index(v.group), info.name, v.run.__code__.co_firstlineno, v)
            for v in vars(module).values()
            if isinstance(v, Case) and v.run.__module__ == module.__name__
        )
    out: dict[str, Case] = {}
    for *_, c in sorted(found, key=lambda f: f[:3]):
        if c.name in out:
            raise ConfigError(f"two campaign cases are named {c.name}")
        out[c.name] = c
    return out
