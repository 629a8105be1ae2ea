"""The console's rigid fit (api/static/rigid.js, run with node): it finds the rotation and
translation between two ticks' positions, as numpy's least squares does, and its
composition and inverse undo each other."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

RIGID = Path(__file__).resolve().parents[2] / "api" / "static" / "rigid.js"


def run_js(body: str) -> object:
    node = shutil.which("node")
    if node is None:
        if os.environ.get("CI"):
            pytest.fail("node is not installed (`make debian-tools`)")
        pytest.skip("node is not installed")
    script = f"const R = require({json.dumps(str(RIGID))});\n{body}"
    out = subprocess.run([node, "-e", script], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_fit_recovers_a_turn_and_a_shift_through_noise_and_missing_robots() -> None:
    rng = np.random.default_rng(7)
    before = rng.uniform(0, 1, (50, 2))
    a = 0.3
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    after = before @ rot.T + [0.2, -0.1] + rng.normal(0, 0.002, (50, 2))
    prev = {i: list(p) for i, p in enumerate(before) if i != 3}  # robot 3 is new this tick
    now = {i: list(p) for i, p in enumerate(after) if i != 7}  # robot 7 went silent
    T = run_js(
        f"const now = new Map(Object.entries({json.dumps(now)}));"
        f"const prev = new Map(Object.entries({json.dumps(prev)}));"
        "console.log(JSON.stringify(R.rigidFit(now, prev)));"
    )
    assert isinstance(T, dict)
    # least squares in numpy (Kabsch, no reflection) over the robots in both
    ids = sorted(set(prev) & set(now))
    p, q = after[ids], before[ids]
    h = (p - p.mean(0)).T @ (q - q.mean(0))
    u, _, vt = np.linalg.svd(h)
    want = vt.T @ np.diag([1.0, np.sign(np.linalg.det(vt.T @ u.T))]) @ u.T
    got = np.array([[T["c"], -T["s"]], [T["s"], T["c"]]])
    assert np.allclose(got, want, atol=1e-9)
    assert np.isclose(np.arctan2(T["s"], T["c"]), -a, atol=5e-3)  # the turn undone
    mapped = p @ got.T + [T["tx"], T["ty"]]
    assert np.sqrt(np.mean(np.sum((mapped - q) ** 2, axis=1))) < 0.004  # to the noise


def test_fewer_than_three_shared_robots_give_no_fit() -> None:
    got = run_js(
        "const a = new Map([[1, [0, 0]], [2, [1, 0]], [3, [0, 1]]]);"
        "const b = new Map([[1, [0, 0]], [2, [1, 0]], [9, [0, 1]]]);"
        "console.log(JSON.stringify(R.rigidFit(a, b)));"
    )
    assert got is None


def test_composition_and_inverse_return_a_point() -> None:
    got = run_js(
        "const A = { c: Math.cos(0.5), s: Math.sin(0.5), tx: 1, ty: 2 };"
        "const B = { c: Math.cos(-1.2), s: Math.sin(-1.2), tx: -0.3, ty: 0.7 };"
        "const AB = R.rigidThen(A, B);"  # A, then B
        "const [x, y] = R.rigidApply(B, ...R.rigidApply(A, 0.4, -0.8));"
        "const [u, v] = R.rigidApply(R.rigidInverse(AB), x, y);"
        "console.log(JSON.stringify([R.rigidApply(AB, 0.4, -0.8), [x, y], [u, v]]));"
    )
    assert isinstance(got, list)
    composed, stepwise, back = (np.array(v) for v in got)
    assert np.allclose(composed, stepwise, atol=1e-12)
    assert np.allclose(back, [0.4, -0.8], atol=1e-12)
