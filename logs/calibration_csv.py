"""A range-error calibration, the CSV the empirical error model is drawn from:

    true_m,err_m
    1.02,0.013

one row per measured range: the true distance and the error the sensor made (m); lines
starting with # are comments.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dcl_gcs.errors import ConfigError


def load_calibration_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(true_m, err_m) arrays from a CSV with columns true_m,err_m (header row required)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"calibration file not found: {p}")
    try:
        lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text CSV") from None
    if not lines:
        raise ConfigError(f"{p}: empty calibration file")
    head = [h.strip() for h in lines[0].split(",")]
    if "true_m" not in head or "err_m" not in head:
        raise ConfigError(f"{p}: the header must name columns true_m and err_m, got {lines[0]!r}")
    it, ie = head.index("true_m"), head.index("err_m")
    try:
        rows = [ln.split(",") for ln in lines[1:]]
        true_m = np.array([float(r[it]) for r in rows])
        err_m = np.array([float(r[ie]) for r in rows])
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"{p}: not a CSV of true_m,err_m numbers ({exc})") from None
    return true_m, err_m
