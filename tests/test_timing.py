"""Timing: TOPPRA and Ruckig trajectories respect every limit, start and end at rest where asked, follow the
path they were given, and TOPPRA is close to the analytic time optimum."""

import numpy as np
import pytest

from executive.config import load_config
from planning.retime import ArmLimits, limit_violations, make_retimer
from planning.retime.blended_path import BlendedPath, reduce_waypoints
from planning.trajectory import Trajectory


def _random_polyline(robot_model, rng, n=5, step=0.5):
    lim = robot_model.limits("right")
    mid = 0.5 * (lim.lower + lim.upper)
    W = mid + np.cumsum(rng.uniform(-step, step, (n, 7)), axis=0)
    return np.clip(W, lim.lower + 0.05, lim.upper - 0.05)


def _check_samples(traj: Trajectory, limits: ArmLimits, W: np.ndarray, tol: float):
    assert traj.dt == pytest.approx(1 / 250)
    assert np.allclose(np.diff(traj.t), traj.dt)
    assert limit_violations(traj, limits, tol) == []
    assert np.all(np.abs(traj.qd) <= limits.velocity * (1 + tol))
    assert np.all(np.abs(traj.qdd) <= limits.acceleration * (1 + tol))
    assert np.all(traj.q >= limits.lower - 1e-6) and np.all(traj.q <= limits.upper + 1e-6)
    np.testing.assert_allclose(traj.q[0], W[0], atol=1e-9)
    np.testing.assert_allclose(traj.q[-1], W[-1], atol=1e-9)
    assert np.abs(traj.qd[0]).max() < 1e-9 and np.abs(traj.qd[-1]).max() < 1e-9
    # q, qd and qdd are consistent: finite differences match the analytic derivatives.
    fd = np.diff(traj.q, axis=0) / traj.dt
    mean_qd = 0.5 * (traj.qd[1:] + traj.qd[:-1])
    assert np.abs(fd - mean_qd).max() <= limits.acceleration.max() * traj.dt


@pytest.mark.parametrize("seed", range(4))
def test_toppra_samples_respect_limits_and_end_at_rest(cfg, robot_model, seed):
    rng = np.random.default_rng(seed)
    W = _random_polyline(robot_model, rng)
    retimer = make_retimer(cfg, robot_model, "right", "toppra")
    res = retimer.retime(W)
    assert res.success, res.reason
    _check_samples(res.trajectory, retimer.limits, W, cfg.limits.tolerance)
    # Sampling adds at most one control period to the continuous duration.
    assert res.duration_planned <= res.trajectory.duration <= res.duration_planned + res.trajectory.dt + 1e-9
    # The smoothed path stays within the allowed deviation of the polyline.
    assert res.path.max_deviation_from(W) <= cfg.planning.timing.max_deviation + 1e-9


def test_toppra_matches_the_analytic_optimum_of_a_straight_move(cfg, robot_model):
    """One joint, rest to rest: the optimum is a trapezoid (or triangle) of velocity."""
    retimer = make_retimer(cfg, robot_model, "right", "toppra")
    lim = retimer.limits
    for joint, dist in ((0, 2.0), (4, 3.0), (2, 0.1)):
        W = np.zeros((2, 7))
        W[1, joint] = dist
        v, a = lim.velocity[joint], lim.acceleration[joint]
        optimal = dist / v + v / a if dist > v * v / a else 2 * np.sqrt(dist / a)
        res = retimer.retime(W)
        assert res.success
        # Planned with limit_margin of the limits: at most ~1/sqrt(margin) slower, plus grid effects.
        assert optimal <= res.duration_planned * (1 + 1e-3)
        assert res.duration_planned <= optimal / cfg.planning.timing.limit_margin * 1.02


def test_config_limit_scales_slow_trajectories_down(robot_model):
    cfg = load_config(overrides={"limits": {"velocity_scale": 0.5, "acceleration_scale": 0.25}})
    W = np.zeros((2, 7))
    W[1, 0] = 1.5
    retimer = make_retimer(cfg, robot_model, "right", "toppra")
    traj = retimer.retime(W).trajectory
    full = robot_model.limits("right")
    assert np.abs(traj.qd[:, 0]).max() <= 0.5 * full.velocity[0] * (1 + 1e-3)
    assert np.abs(traj.qdd[:, 0]).max() <= 0.25 * full.acceleration[0] * (1 + 1e-3)


@pytest.mark.parametrize("name", ["toppra", "ruckig"])
def test_a_carry_cruises_at_its_velocity_fraction_and_accelerates_at_its_speed(cfg, robot_model, name):
    """``velocity`` scales the velocity limits alone, ``speed`` the acceleration (and jerk) limits: a long
    one-joint move at speed 0.5 reaches the full velocity and is faster than at 0.5 for all of them."""
    W = np.zeros((2, 7))
    W[1, 0] = 2.0
    full = robot_model.limits("right")
    slow = make_retimer(cfg, robot_model, "right", name, speed=0.5).retime(W)
    cruise = make_retimer(cfg, robot_model, "right", name, speed=0.5, velocity=1.0)
    assert cruise.limits.velocity[0] == pytest.approx(full.velocity[0])
    assert cruise.limits.acceleration[0] == pytest.approx(0.5 * full.acceleration[0])
    res = cruise.retime(W)
    assert res.success and slow.success
    assert np.abs(res.trajectory.qd[:, 0]).max() > 0.9 * full.velocity[0]
    assert np.abs(res.trajectory.qdd[:, 0]).max() <= 0.5 * full.acceleration[0] * (1 + 1e-3)
    # v = 3.14, a = 10 over 2 rad: 0.64 + 0.31 s against 1.27 + 0.16 s.
    assert res.duration_planned < 0.75 * slow.duration_planned
    with pytest.raises(ValueError, match="velocity must be in"):
        make_retimer(cfg, robot_model, "right", name, speed=0.5, velocity=1.5)


def test_start_equals_goal_is_a_trivial_trajectory(cfg, robot_model):
    q = np.array(cfg.robot.home.right)
    for name in ("toppra", "ruckig"):
        res = make_retimer(cfg, robot_model, "right", name).retime(np.vstack([q, q]))
        assert res.success
        assert len(res.trajectory) == 2 and res.trajectory.duration == pytest.approx(1 / 250)
        assert np.all(res.trajectory.q == q) and not res.trajectory.qd.any() and not res.trajectory.qdd.any()


def test_blended_path_is_continuous_and_unit_speed(robot_model):
    rng = np.random.default_rng(3)
    W = _random_polyline(robot_model, rng, n=6)
    path = BlendedPath(W, 0.02)
    s = np.linspace(0, path.length, 4001)
    d1 = path(s, 1)
    assert np.abs(np.linalg.norm(d1, axis=1) - 1).max() < 1e-9
    b = path.breakpoints[1:-1]
    for k in (0, 1):  # position and tangent continuous across piece boundaries
        assert np.abs(path(b - 1e-9, k) - path(b + 1e-9, k)).max() < 1e-6
    fd = np.diff(path(s), axis=0) / np.diff(s)[:, None]
    err = np.abs(fd - path(0.5 * (s[1:] + s[:-1]), 1)).max(axis=1)
    smooth = np.searchsorted(b, s[:-1], side="right") == np.searchsorted(b, s[1:], side="left")  # no curvature jump inside
    assert err[smooth].max() < 1e-3
    np.testing.assert_allclose(path(0.0), W[0], atol=1e-12)
    np.testing.assert_allclose(path(path.length), W[-1], atol=1e-9)
    assert path.max_deviation_from(W) <= 0.02 + 1e-9


def test_reduce_waypoints_keeps_the_polyline_within_tolerance():
    t = np.linspace(0, 1, 50)[:, None]
    W = np.hstack([t, t**2, np.zeros((50, 5))])
    R = reduce_waypoints(W, 1e-3)
    assert 2 < len(R) < 50
    np.testing.assert_array_equal(R[0], W[0])
    np.testing.assert_array_equal(R[-1], W[-1])
    for p in W:  # every original point is close to the reduced polyline
        d = min(np.max(np.abs(p - (a + np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1) * (b - a))))
                for a, b in zip(R[:-1], R[1:]))
        assert d <= 1e-3 + 1e-12


def test_ruckig_is_jerk_limited_and_straight_in_joint_space(cfg, robot_model):
    retimer = make_retimer(cfg, robot_model, "right", "ruckig")
    q0 = np.array(cfg.robot.home.right)
    q1 = q0 + np.array([0.6, -0.3, 0.2, -0.4, -0.8, 0.3, 1.0])
    res = retimer.point_to_point(q0, q1)
    assert res.success, res.reason
    traj = res.trajectory
    assert limit_violations(traj, retimer.limits, cfg.limits.tolerance, check_jerk=True) == []
    # Phase synchronization: every sample lies on the segment q0 -> q1.
    u = (q1 - q0) / np.linalg.norm(q1 - q0)
    rel = traj.q - q0
    off = rel - np.outer(rel @ u, u)
    assert np.abs(off).max() < 1e-6
    np.testing.assert_allclose(traj.q[-1], q1, atol=1e-9)
    assert np.abs(traj.qd[-1]).max() < 1e-9
    # Durations land on the control period.
    assert traj.duration / traj.dt == pytest.approx(round(traj.duration / traj.dt), abs=1e-6)


def test_ruckig_through_rest_passes_every_waypoint(cfg, robot_model):
    rng = np.random.default_rng(5)
    W = _random_polyline(robot_model, rng, n=4, step=0.3)
    res = make_retimer(cfg, robot_model, "right", "ruckig").retime(W)
    assert res.success, res.reason
    traj = res.trajectory
    for w in W:
        assert np.min(np.max(np.abs(traj.q - w), axis=1)) < 1e-9
    # ... and is slower than TOPPRA, which need not stop at the corners.
    toppra = make_retimer(cfg, robot_model, "right", "toppra").retime(W)
    assert toppra.trajectory.duration < traj.duration


def test_ruckig_online_retiming_from_a_moving_state(cfg, robot_model):
    retimer = make_retimer(cfg, robot_model, "right", "ruckig")
    q0 = np.array(cfg.robot.home.right)
    moving = retimer.point_to_point(q0, q0 + np.array([0.8, 0.5, -0.5, -0.5, -0.8, 0.5, 0.8])).trajectory
    k = len(moving) // 3
    q, qd, qdd = moving.q[k], moving.qd[k], moving.qdd[k]
    assert np.abs(qd).max() > 0.1
    redirect = retimer.online(q, qd, qdd, q0)
    assert redirect.success, redirect.reason
    np.testing.assert_allclose(redirect.trajectory.q[0], q, atol=1e-9)
    np.testing.assert_allclose(redirect.trajectory.qd[0], qd, atol=1e-9)
    np.testing.assert_allclose(redirect.trajectory.q[-1], q0, atol=1e-9)
    stop = retimer.stop(q, qd, qdd)
    assert stop.success, stop.reason
    assert np.abs(stop.trajectory.qd[-1]).max() < 1e-9
    assert stop.trajectory.duration < redirect.trajectory.duration


def test_limit_violations_name_the_joint_and_limit(cfg, robot_model):
    limits = ArmLimits.of(robot_model, "right", cfg.limits)
    names = robot_model.joint_names("right")
    t = np.array([0.0, 0.004])
    q = np.zeros((2, 7))
    qd = np.zeros((2, 7))
    qd[1, 3] = limits.velocity[3] * 1.2
    bad = Trajectory("right", names, 0.004, t, q, qd, np.zeros((2, 7)))
    out = limit_violations(bad, limits, 1e-3)
    assert len(out) == 1 and names[3] in out[0] and "velocity" in out[0]
