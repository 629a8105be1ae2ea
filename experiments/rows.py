"""The rows of the results tables, typed: one frozen dataclass per table.

A row's field order is its table's column order (see `table.py`); units are in the names.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ResultRow:
    """One trial of one point and method (results.csv), at its last iteration or, for the
    sparsity curves, at a recorded one. uav_node is -1 and uav_distance_m NaN without a UAV;
    ale and rmse_m are NaN for a recorded iteration of a diverged trial."""

    experiment: str
    panel: str
    x_name: str
    x: float
    method: str
    seed: int
    iteration: int
    formation: str
    robots: int
    side_m: float
    radius_m: float
    noise_std_m: float
    uav_node: int
    uav_distance_m: float
    alpha: float
    beta: float
    iterations: int
    ale: float
    rmse_m: float
    diverged: bool

    @property
    def is_final(self) -> bool:
        """Whether the row is the trial's result (not a recorded iteration on the way)."""
        return self.iteration == self.iterations


@dataclass(frozen=True)
class PositionRow:
    """One node's truth and final estimate in one trial of the formation experiment
    (positions.csv); ale is the trial's."""

    experiment: str
    method: str
    seed: int
    node: int
    is_uav: bool
    truth_x_m: float
    truth_y_m: float
    estimate_x_m: float
    estimate_y_m: float
    ale: float


@dataclass(frozen=True)
class BoundRow:
    """Theorem 1's bounds on beta for one panel's scenario (theorem_bounds.csv): the median
    over S1 edges of each edge's lower and upper bound, and the interval every edge allows."""

    panel: str
    robots: int
    radius_m: float
    eta: float
    s1_edges: int
    median_lower: float
    median_upper: float
    feasible_lower: float
    feasible_upper: float
