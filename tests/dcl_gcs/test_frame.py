"""The swarm frame an autopilot fuses: anchored NED positions, no jumps, reset_counter."""

import math

import numpy as np
import pytest

from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate
from dcl_gcs.frame import (
    Anchor,
    FramedEstimate,
    FrameSpec,
    SwarmFrame,
    extrapolate,
    parse_anchor,
)
from dcl_gcs.scenario import make_scenario
from tests.dcl_gcs.driving import SEC, drive


def _rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _estimate(truth: np.ndarray, gauge: np.ndarray, shift: np.ndarray, t_ns: int, rng=None):
    """truth (n, 2) seen through an arbitrary engine frame, optionally with 0.01 m noise."""
    pos = truth @ gauge.T + shift
    if rng is not None:
        pos = pos + rng.normal(0.0, 0.01, pos.shape)
    ids = tuple(range(1, len(truth) + 1))
    return Estimate(t_ns, t_ns // SEC, "test", ids, pos, 20, 0.0, 0, uav_ids=(1,))


def _framed(frame: SwarmFrame, est: Estimate, epoch: int = 0) -> FramedEstimate:
    """frame.update(est), which frames it (two or more robots finite in every use here)."""
    out = frame.update(est, epoch=epoch)
    assert out is not None
    return out


def _lattice(n: int = 25) -> np.ndarray:
    return make_scenario("lattice", n, emitter=None).truth_m * 10.0  # 10 m square


def test_parse_anchor_and_bad_specs():
    assert parse_anchor("3:1.5,-2") == Anchor(3, 1.5, -2.0)
    for bad in ("3", "3:1", "x:1,2", "3:nan,1"):
        with pytest.raises(ConfigError):
            parse_anchor(bad)
    with pytest.raises(ConfigError):
        FrameSpec(anchors=(Anchor(1, 0, 0),))
    with pytest.raises(ConfigError):
        FrameSpec(anchors=(Anchor(1, 0, 0), Anchor(2, 0, 0)))


def test_three_anchors_give_the_truth_whatever_the_engine_frame():
    rng = np.random.default_rng(1)
    truth = _lattice()
    spec = FrameSpec(anchors=tuple(Anchor(r, *truth[r - 1]) for r in (1, 5, 21)))
    for mirror in (1.0, -1.0):
        frame = SwarmFrame(spec)
        gauge = _rot(rng.uniform(-3, 3)) @ np.diag([1.0, mirror])
        out = frame.update(_estimate(truth, gauge, rng.normal(0, 50, 2), 0, rng))
        assert out is not None and out.basis == "anchors" and out.mirror_known
        assert np.max(np.linalg.norm(out.ned_m[:, :2] - truth, axis=1)) < 0.05


def test_two_anchors_fix_heading_and_hold_the_mirror():
    """Two anchors cannot tell the swarm from its mirror image across their line: the
    frame says so (mirror_known False) and keeps the engine's handedness."""
    rng = np.random.default_rng(2)
    truth = _lattice()
    spec = FrameSpec(anchors=(Anchor(1, *truth[0]), Anchor(25, *truth[24])))
    frame = SwarmFrame(spec)
    out = frame.update(_estimate(truth, _rot(1.0), np.array([7.0, -3.0]), 0, rng))
    assert out is not None and not out.mirror_known
    assert np.max(np.linalg.norm(out.ned_m[:, :2] - truth, axis=1)) < 0.05


def test_z_is_down_from_the_reported_altitude():
    truth = _lattice(9)
    frame = SwarmFrame()
    out = frame.update(_estimate(truth, np.eye(2), np.zeros(2), 0), {1: 12.5})
    assert out is not None and out.ned_m[0, 2] == -12.5 and out.ned_m[1, 2] == 0.0


def test_convention_puts_the_uav_at_the_origin_and_north_towards_the_named_robot():
    truth = _lattice(9)
    frame = SwarmFrame(FrameSpec(toward_id=3))
    out = frame.update(_estimate(truth, _rot(2.0), np.array([4.0, 4.0]), 0))
    assert out is not None and out.basis == "convention"
    assert np.allclose(out.ned_m[0], 0.0)
    n, e, _ = out.ned_m[2]
    assert n > 0 and abs(e) < 1e-9


def test_no_jump_over_1000_ticks_of_a_static_swarm_and_a_forced_reset_counts():
    """The engine's frame wanders (a slow spin and drift, noise 0.01 m): the swarm frame
    stays put, reset_counter stays 0; a reset and a method change each count once."""
    rng = np.random.default_rng(3)
    truth = _lattice()
    spec = FrameSpec(anchors=(Anchor(1, *truth[0]), Anchor(25, *truth[24])))
    frame = SwarmFrame(spec)
    prev = None
    worst = 0.0
    for k in range(1000):
        gauge = _rot(0.01 * k) @ np.diag([1.0, -1.0])
        out = frame.update(_estimate(truth, gauge, np.array([0.02 * k, 1.0]), k * SEC // 10, rng))
        assert out is not None
        if prev is not None:
            worst = max(worst, float(np.max(np.linalg.norm(out.ned_m - prev.ned_m, axis=1))))
        prev = out
    assert worst < 0.1 and prev is not None and prev.reset_counter == 0
    frame.reset()
    assert _framed(frame, _estimate(truth, np.eye(2), np.zeros(2), 0)).reset_counter == 1
    assert _framed(frame, _estimate(truth, np.eye(2), np.zeros(2), 0), epoch=1).reset_counter == 2


def test_a_change_of_basis_or_heading_robot_is_a_counted_jump():
    truth = _lattice(9)
    frame = SwarmFrame(FrameSpec(anchors=(Anchor(8, *truth[7]), Anchor(9, *truth[8]))))
    est = _estimate(truth, _rot(1.0), np.zeros(2), 0)
    few = Estimate(0, 0, "test", est.robot_ids[:7], est.position_m[:7], 20, 0.0, 0, uav_ids=(1,))
    assert _framed(frame, few).basis == "convention"
    assert _framed(frame, few).reset_counter == 0
    out = _framed(frame, est)  # the anchors are heard: the frame jumps to theirs
    assert out.basis == "anchors" and out.reset_counter == 1
    conv = SwarmFrame(FrameSpec(toward_id=5))  # north towards the centre robot ...
    conv.update(est)
    keep = [k for k in range(9) if k != 4]
    ids = tuple(est.robot_ids[k] for k in keep)
    gone = Estimate(0, 1, "test", ids, est.position_m[keep], 20, 0.0, 0, uav_ids=(1,))
    assert _framed(conv, gone).reset_counter == 1  # ... until it vanishes: heading changes


def _mirror(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = (b - a) / np.linalg.norm(b - a)
    d = pts - a
    return a + 2 * np.outer(d @ u, u) - d


def test_extrapolation_moves_on_at_the_last_velocity_for_a_bounded_time():
    truth = _lattice(4)
    frame = SwarmFrame(FrameSpec(anchors=(Anchor(1, *truth[0]), Anchor(2, *truth[1]))))
    a = _framed(frame, _estimate(truth, np.eye(2), np.zeros(2), 0))
    moved = truth.copy()
    moved[3] += [0.1, 0.0]
    b = _framed(frame, _estimate(moved, np.eye(2), np.zeros(2), SEC // 10))
    at = extrapolate(a, b, SEC // 10 + SEC // 20, SEC // 10)
    assert np.allclose(at[3, :2], moved[3] + [0.05, 0.0])
    far = extrapolate(a, b, 10 * SEC, SEC // 10)
    assert np.allclose(far[3, :2], moved[3] + [0.1, 0.0])


def test_the_real_engine_in_the_anchored_frame_is_within_5_cm_of_the_truth():
    sc = make_scenario("lattice", 25, radius_m=0.67, noise_std_m=0.01, emitter=None, seed=4)
    engine = Localizer(EngineConfig(method="central", radius_m=0.67, seed=4))
    frame = SwarmFrame(FrameSpec(anchors=tuple(Anchor(r, *sc.truth_m[r - 1]) for r in (1, 25))))
    est = drive(engine, sc, 30)
    out = frame.update(est)
    assert out is not None
    truth = sc.truth_m[[r - 1 for r in out.robot_ids]]
    err = np.linalg.norm(out.ned_m[:, :2] - truth, axis=1)
    # two anchors: the truth, or its mirror image across the anchors' line (mirror_known False)
    mirror = _mirror(truth, sc.truth_m[0], sc.truth_m[24])
    mirrored = np.linalg.norm(out.ned_m[:, :2] - mirror, axis=1)
    assert not out.mirror_known
    assert min(err.max(), mirrored.max()) < 0.05


def test_reported_positions_anchor_the_frame():
    """A UAV that knows where it is (its own GPS or flow) places the frame; two such
    reports fix the heading as anchors do."""
    truth = _lattice(9)
    est = _estimate(truth, _rot(0.4), np.array([9.0, 9.0]), 0)
    one = SwarmFrame(FrameSpec(toward_id=3)).update(est, reported_ne={1: (100.0, 50.0)})
    assert one is not None and one.basis == "uav"
    assert np.allclose(one.ned_m[0, :2], [100.0, 50.0])
    two = SwarmFrame().update(est, reported_ne={1: tuple(truth[0]), 9: tuple(truth[8])})
    assert two is not None and two.basis == "anchors"
    err = np.linalg.norm(two.ned_m[:, :2] - truth, axis=1)
    assert err.max() < 1e-9 or np.allclose(two.ned_m[[0, 8], :2], truth[[0, 8]])
