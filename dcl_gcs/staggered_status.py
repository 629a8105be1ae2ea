"""A large swarm's status assessed a slice at a time (the engine's, from STATUS_LAZY_FROM robots).

The engine's whole assessment (`assess_problem` without pair, group or refined flips) costs
about 60 ms at 10,000 robots, two thirds of it the single-robot flip test; run once every
STATUS_EVERY ticks, it made those ticks the service's slowest. Here the graph's part
(components, the rigid body) runs on the first tick of every STATUS_EVERY,
and the flip test on each of the others for one slice of the robots (index mod
STATUS_EVERY - 1): every robot is still tested once every STATUS_EVERY ticks, and no tick
pays for all of them. Deterministic: the same events give the same statuses at the same
ticks. Positions never depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcl_gcs.localizability import UNLOCALIZABLE, Rigidity, flip_slice, rigidity, status_of
from dcl_gcs.solver import Problem


@dataclass
class StaggeredStatus:
    """ids: the robots (in engine order) the graph's pass saw; topology: what the pass's
    graph was (a key: an unchanged graph keeps its rigidity); flip: (n,) the robots' latest
    flip flags (True for a slice that was heaped)."""

    ids: tuple[int, ...]
    topology: object
    rigidity: Rigidity
    uav: int | None
    flip: np.ndarray

    def statuses(self, ids: tuple[int, ...]) -> tuple[str, ...]:
        """The status of each of `ids` (the engine's robots now); one the graph's pass did
        not see is `unlocalizable` until the next pass."""
        mine = status_of(self.rigidity, self.flip, self.uav)
        if ids == self.ids:
            return mine
        by_id = dict(zip(self.ids, mine, strict=True))
        return tuple(by_id.get(r, UNLOCALIZABLE) for r in ids)


def advance_status(
    state: StaggeredStatus | None,
    phase: int,
    slices: int,
    problem: Problem,
    estimate_m: np.ndarray,
    ids: tuple[int, ...],
    uav: int | None,
    sigma_m: float | None,
    topology: object = None,
) -> StaggeredStatus:
    """One tick's share: phase 0 (or no state yet) the graph's pass, carrying each robot's
    flip flag over by id (an equal, non-None `topology` key keeps the rigidity as it is);
    phase k in 1..slices the flip test of robots k-1, k-1+slices, ... (skipped while the
    robots differ from the pass's)."""
    if phase == 0 or state is None:
        if state is not None and topology is not None and topology == state.topology:
            return state
        keep = ~problem.gated
        r = rigidity(problem.n_nodes, problem.edge_i[keep], problem.edge_j[keep], uav)
        flip = np.zeros(problem.n_nodes, dtype=bool)
        if state is not None:
            was = dict(zip(state.ids, state.flip.tolist(), strict=True))
            flip[:] = [was.get(rid, False) for rid in ids]
        return StaggeredStatus(ids, topology, r, uav, flip)
    if ids != state.ids:
        return state
    nodes = np.arange(phase - 1, len(ids), slices, dtype=np.int64)
    if nodes.size:
        state.flip[nodes] = flip_slice(problem, estimate_m, state.rigidity, sigma_m, nodes)[nodes]
    return state
