"""The localization methods, by name, and how each turns a measured graph into a Problem.

| name        | UAV ranges to all | S1 edges | paper                          |
|-------------|-------------------|----------|--------------------------------|
| baseline    | no                | no       | eq. 1 (Calafiore et al. 2012)  |
| emitter     | yes               | no       | "Emitter-based localization"   |
| s1          | no                | yes      | "S1-Edge localization"         |
| dcl-sparse  | yes               | yes      | Alg. 1                         |

Without the UAV's long edges the UAV node is an ordinary robot of the swarm.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dcl_gcs.errors import ConfigError
from dcl_gcs.graph import RangeGraph, S1Edges, s1_edges
from dcl_gcs.solver import Problem, SolverConfig, SolveResult, curvature_floor

SolveFn = Callable[[Problem, np.ndarray, SolverConfig, int | None], SolveResult]
# ... with a memo the caller keeps between its solves (one per engine, emptied on a reset)
MemoSolveFn = Callable[[Problem, np.ndarray, SolverConfig, int | None, dict[str, Any]], SolveResult]


@dataclass(frozen=True)
class Method:
    """A named method: which edges it uses and the solver that runs it.

    solver: "module:function" of its SolveFn, imported on the first solve, so that
    importing the registry (the CLI's `--help`) does not import scipy.
    batchable: its solver is the synchronous kernel, so many trials can run as one
    disjoint-union problem (see `dcl_gcs.trials`).
    memo: its solver takes a fifth argument, a dict it may keep state in between an
    engine's solves (`solve_memo`; a full solve passes none).
    """

    name: str
    uses_emitter: bool
    uses_s1: bool
    summary: str
    solver: str = "dcl_gcs.solver:iterate"
    batchable: bool = True
    memo: bool = False

    @property
    def solve(self) -> SolveFn:
        module, _, func = self.solver.partition(":")
        fn: SolveFn = getattr(importlib.import_module(module), func)
        return fn

    @property
    def solve_memo(self) -> MemoSolveFn:
        """The solver, taking the caller's memo (only for a method with `memo`)."""
        if not self.memo:
            raise ConfigError(f"method {self.name!r} keeps no memo")
        fn: MemoSolveFn = self.solve  # type: ignore[assignment]
        return fn


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("baseline", False, False, "gradient on measured ranges (paper eq. 1)"),
        Method("emitter", True, False, "baseline plus the UAV's ranges to every robot"),
        Method("s1", False, True, "baseline plus shadow 1-hop edges"),
        Method("dcl-sparse", True, True, "UAV ranges and S1 edges (paper Alg. 1)"),
    )
}
PAPER_METHODS = ("baseline", "emitter", "s1", "dcl-sparse")


def register(method: Method) -> None:
    """Add a method to the registry (used by methods beyond the paper)."""
    METHODS[method.name] = method


register(
    Method(
        "central",
        True,
        False,
        "centralized reference: MDS-MAP then Levenberg-Marquardt with non-neighbour hinges",
        solver="dcl_gcs.central:solve",
        batchable=False,
    )
)
register(
    Method(
        "dcl-mds",
        True,
        True,
        "distributed stress majorization: DV start, 2-hop hinges, flip repair (beyond the paper)",
        solver="dcl_gcs.dcl_mds:solve",
        batchable=False,
        memo=True,
    )
)


def get_method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise ConfigError(f"unknown method {name!r}; choose from {', '.join(METHODS)}") from None


def parse_methods(text: str) -> list[str]:
    """`all` or a comma list of method names, validated."""
    names = (
        list(METHODS)
        if text.strip() == "all"
        else [t.strip() for t in text.split(",") if t.strip()]
    )
    if not names:
        raise ConfigError("no method given")
    for name in names:
        get_method(name)
    return names


def build_problem(
    graph: RangeGraph, method: Method, cfg: SolverConfig, radius_m: float, s1: S1Edges | None = None
) -> Problem:
    """The edges `method` uses on `graph`, with their gains.

    graph: measured with the UAV's edges where the scenario has a UAV; methods that do not
    use them drop them here. s1: precomputed S1 edges of `graph` (computed if None).
    """
    g = graph if method.uses_emitter else graph.ground()
    ei, ej, tgt = [g.edge_i], [g.edge_j], [g.range_m]
    gain = [np.full(g.n_edges, cfg.alpha)]
    gated = [np.zeros(g.n_edges, dtype=bool)]
    emitter_edge = [np.asarray(g.via_emitter, dtype=bool)]
    if method.uses_s1:
        s = s1_edges(graph) if s1 is None else s1
        ei.append(s.edge_i)
        ej.append(s.edge_k)
        tgt.append(s.zhat_m)
        gain.append(np.full(s.n_edges, cfg.beta))
        gated.append(np.ones(s.n_edges, dtype=bool))
        emitter_edge.append(np.zeros(s.n_edges, dtype=bool))
    return Problem(
        n_nodes=graph.n_nodes,
        edge_i=np.concatenate(ei),
        edge_j=np.concatenate(ej),
        target_m=np.concatenate(tgt),
        gain=np.concatenate(gain),
        gated=np.concatenate(gated),
        radius_m=float(radius_m),
        emitter_edge=np.concatenate(emitter_edge),
        curvature_floor_m2=curvature_floor(cfg, radius_m),
    )
