"""Test motions: jerk-limited point-to-point trajectories (Ruckig) between IK solutions (PinocchioIK).

Real trajectories within the YuMi's limits (robot.model.RobotModel.limits), made without the planner,
so the backend tests do not depend on it.
"""

from __future__ import annotations

import numpy as np
import ruckig

from planning.ik import PinocchioIK
from planning.trajectory import Trajectory
from robot.model import RobotModel
from robot.transforms import make_T, rpy_to_matrix


def top_down(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    """A top-down TCP pose (rpy [pi, 0, yaw]) at (x, y, z) [m]."""
    return make_T(rpy_to_matrix([np.pi, 0.0, yaw]), [x, y, z])


def solve(robot: RobotModel, arm: str, T_world_tcp: np.ndarray, q_seed_full: np.ndarray) -> np.ndarray:
    """The arm's 7 joints reaching ``T_world_tcp`` from the seed (raises when IK fails: a test bug)."""
    res = PinocchioIK(robot, arm, time_budget_s=0.5).solve(T_world_tcp, q_seed_full, rng=np.random.default_rng(0))
    assert res.success, res.reason
    return res.q


def ptp(robot: RobotModel, arm: str, q0, q1, dt: float, scale: float = 1.0) -> Trajectory:
    """Rest-to-rest, time-synchronized, jerk-limited motion from ``q0`` to ``q1`` sampled every ``dt`` [s]."""
    lim = robot.limits(arm)
    n = 7
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = list(q0), list(q1)
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(scale * lim.velocity)
    inp.max_acceleration = list(scale * lim.acceleration)
    inp.max_jerk = list(scale * lim.jerk)
    traj = ruckig.Trajectory(n)
    result = ruckig.Ruckig(n).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    steps = max(1, int(np.ceil(traj.duration / dt)))
    t = np.linspace(0.0, steps * dt, steps + 1)
    samples = [traj.at_time(min(ti, traj.duration)) for ti in t]
    q, qd, qdd = (np.array([s[k] for s in samples]) for k in range(3))
    qd[-1] = qdd[-1] = 0.0
    return Trajectory(arm, robot.joint_names(arm), dt, t, q, qd, qdd)


def line(robot: RobotModel, arm: str, q_start: np.ndarray, q_base_full: np.ndarray, p_end, dt: float,
         step_m: float = 0.005, scale: float = 0.5) -> Trajectory:
    """A straight TCP line from the TCP at ``q_start`` to ``p_end`` [m], orientation kept.

    IK every ``step_m`` along the line (each seeded from the last), a cubic spline through the
    solutions in a path parameter s, and a rest-to-rest jerk-limited Ruckig profile for s(t) whose
    limits keep every joint within ``scale`` x its velocity, acceleration and jerk limits.
    """
    from scipy.interpolate import CubicSpline

    q_full = robot.compose({arm: q_start}, q_base_full)
    T0 = robot.fk(q_full, robot.tcp_frame(arm))
    p0, p1 = T0[:3, 3], np.asarray(p_end, dtype=float)
    n = max(2, int(np.ceil(np.linalg.norm(p1 - p0) / step_m)) + 1)
    qs = [np.asarray(q_start, dtype=float)]
    for s in np.linspace(0.0, 1.0, n)[1:]:
        T = T0.copy()
        T[:3, 3] = (1 - s) * p0 + s * p1
        qs.append(solve(robot, arm, T, robot.compose({arm: qs[-1]}, q_base_full)))
        assert np.max(np.abs(qs[-1] - qs[-2])) < 0.2, "IK jumped to another branch along the line"
    s_knots = np.linspace(0.0, 1.0, n)
    spline = CubicSpline(s_knots, np.array(qs), axis=0)
    s_fine = np.linspace(0.0, 1.0, 200)
    d1 = np.max(np.abs(spline(s_fine, 1)), axis=0) + 1e-9
    d2 = np.max(np.abs(spline(s_fine, 2)), axis=0) + 1e-9
    lim = robot.limits(arm)
    v = scale * lim.velocity
    a = scale * lim.acceleration
    j = scale * lim.jerk
    v_s = float(min(np.min(v / d1), np.min(np.sqrt(a / (2.0 * d2)))))
    a_s = float(np.min(a / (2.0 * d1)))
    j_s = float(np.min(j / (3.0 * d1)))
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [1.0]
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v_s], [a_s], [j_s]
    prof = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(inp, prof)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    steps = max(1, int(np.ceil(prof.duration / dt)))
    t = np.linspace(0.0, steps * dt, steps + 1)
    sv = np.array([prof.at_time(min(ti, prof.duration)) for ti in t])[:, :, 0]  # (N, 3): s, s', s''
    s, sd, sdd = np.clip(sv[:, 0], 0.0, 1.0), sv[:, 1], sv[:, 2]
    q = spline(s)
    qd = spline(s, 1) * sd[:, None]
    qdd = spline(s, 2) * (sd**2)[:, None] + spline(s, 1) * sdd[:, None]
    q[-1], qd[-1], qdd[-1] = qs[-1], 0.0, 0.0
    return Trajectory(arm, robot.joint_names(arm), dt, t, q, qd, qdd)
