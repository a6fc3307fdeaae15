"""Time-optimal timing of a joint path with TOPPRA under joint velocity and acceleration limits.

The polyline from the planner becomes a :class:`~planning.retime.blended_path.BlendedPath` (corners
rounded within ``planning.timing.max_deviation``), TOPPRA finds the fastest path velocity profile that
keeps every joint within ``limit_margin`` of its velocity and acceleration limits, starting and ending
at rest, and the result is sampled at the control rate. Between grid points the acceleration can
exceed the planned bound a little, so the sampled trajectory is checked against the full limits and,
if it breaks one, timed again with slightly tighter limits. TOPPRA does not limit jerk (use the Ruckig
retimer for jerk-limited motions).
"""

from __future__ import annotations

import logging
import time

import numpy as np
import toppra.algorithm as algo
import toppra.constraint as constraint
from toppra.algorithm.algorithm import ParameterizationReturnCode

from planning.retime.blended_path import BlendedPath
from planning.retime.limits import ArmLimits, limit_violations
from planning.retime.result import RetimeResult
from planning.trajectory import Trajectory

logging.getLogger("toppra").setLevel(logging.WARNING)
#: Attempts with tighter limits after a sampled trajectory broke one, and the factor per attempt.
RETRIES = 3
TIGHTEN = 0.97
#: Distance [rad of path length] of the extra grid point before each piece boundary.
BREAK_EPS = 1e-6
#: Inside a corner arc the curvature vector turns, so its ends alone do not bound the acceleration:
#: grid points every ARC_TURN [rad] of turn.
ARC_TURN = 0.15


class ToppraRetimer:
    """TOPPRA on a blended path; ``retime(waypoints)`` -> :class:`RetimeResult`.

    Args:
        arm: the arm the trajectories are for.
        limits: the arm's (scaled) limits.
        joint_names: the arm's joint names (for the trajectory).
        dt: sample period [s] (1 / control rate).
        gridpoints: TOPPRA grid points (at least; piece boundaries are added).
        limit_margin: fraction of each limit TOPPRA plans with.
        max_deviation: corner rounding [rad].
        tolerance: relative slack of the final limit check.
    """

    name = "toppra"

    def __init__(self, arm: str, limits: ArmLimits, joint_names: tuple[str, ...], dt: float, gridpoints: int = 100,
                 limit_margin: float = 0.995, max_deviation: float = 0.01, tolerance: float = 1e-3):
        self.arm, self.limits, self.joint_names, self.dt = arm, limits, tuple(joint_names), dt
        self.gridpoints, self.limit_margin = gridpoints, limit_margin
        self.max_deviation, self.tolerance = max_deviation, tolerance

    def _grid(self, path: BlendedPath) -> np.ndarray:
        grid = np.linspace(0.0, path.length, self.gridpoints + 1)
        # A grid point on each side of every piece boundary, so no interval spans a curvature jump.
        b = path.breakpoints[1:-1]
        grid = np.union1d(grid, np.concatenate([b, np.maximum(b - BREAK_EPS, 0.0), path.arc_points(ARC_TURN)]))
        keep = np.concatenate([[True], np.diff(grid) > 1e-7])
        grid = grid[keep]
        grid[-1] = path.length
        return grid

    def _constraints(self, scale: float) -> list:
        """TOPPRA's joint velocity and acceleration constraints at ``scale`` times the limits (kept per scale)."""
        key = round(scale, 9)
        cache = self.__dict__.setdefault("_constraint_cache", {})
        if key not in cache:
            v = self.limits.velocity * scale
            a = self.limits.acceleration * scale
            cache[key] = [constraint.JointVelocityConstraint(np.column_stack([-v, v])),
                          constraint.JointAccelerationConstraint(np.column_stack([-a, a]),
                                                                 discretization_scheme=constraint.DiscretizationType.Interpolation)]
        return cache[key]

    def parameterize(self, path: BlendedPath, scale: float) -> "PathProfile | None":
        """TOPPRA's path-velocity profile for ``path`` with the limits times ``scale`` (None when infeasible)."""
        inst = algo.TOPPRA(self._constraints(scale), path, gridpoints=self._grid(path), solver_wrapper="seidel")
        inst.compute_parameterization(0.0, 0.0)
        data = inst.problem_data
        if data.return_code != ParameterizationReturnCode.Ok:
            return None
        return PathProfile(path, np.asarray(data.gridpoints, float), np.asarray(data.sd_vec, float))

    def retime(self, waypoints: np.ndarray) -> RetimeResult:
        """The fastest trajectory along the (blended) polyline ``waypoints`` (M x 7) from rest to rest."""
        t0 = time.perf_counter()
        W = np.asarray(waypoints, dtype=float)
        path = BlendedPath(W, self.max_deviation)
        if path.length < 1e-9:
            return RetimeResult(True, trivial_trajectory(self.arm, W[0], self.joint_names, self.dt), 0.0, 1.0,
                                time_s=time.perf_counter() - t0, path=path, off_polyline=np.zeros(2, bool))
        scale = self.limit_margin
        violations: list[str] = []
        for attempt in range(1, RETRIES + 2):
            traj = self.parameterize(path, scale)
            if traj is None:
                return RetimeResult(False, None, reason="TOPPRA found no feasible parameterization",
                                    time_s=time.perf_counter() - t0, path=path)
            sampled = traj.sample(self.arm, self.joint_names, self.dt)
            violations = limit_violations(sampled, self.limits, self.tolerance)
            if not violations:
                return RetimeResult(True, sampled, traj.duration, scale, time_s=time.perf_counter() - t0,
                                    attempts=attempt, path=path, off_polyline=path.on_arc(traj.sample_s))
            scale *= TIGHTEN
        return RetimeResult(False, None, reason=f"limits still broken after {RETRIES} retries: {violations[0]}",
                            time_s=time.perf_counter() - t0, path=path)


class PathProfile:
    """A path-velocity profile ``sd(s)`` on grid points with constant path acceleration between them
    (TOPPRA's output), evaluated in closed form at any time."""

    def __init__(self, path: BlendedPath, s: np.ndarray, sd: np.ndarray):
        self.path, self.s = path, s
        self.sd = np.maximum(sd, 0.0)
        ds = np.diff(s)
        self.u = (self.sd[1:] ** 2 - self.sd[:-1] ** 2) / (2.0 * ds)  # [1/s^2] path acceleration per interval
        mean = self.sd[1:] + self.sd[:-1]
        dt = np.where(mean > 1e-12, 2.0 * ds / np.maximum(mean, 1e-12), 0.0)
        self.t = np.concatenate([[0.0], np.cumsum(dt)])
        self.duration = float(self.t[-1])

    def sample(self, arm: str, joint_names: tuple[str, ...], dt: float) -> Trajectory:
        """Samples every ``dt`` [s] from 0 up to the first sample at or after the end (held there, at rest)."""
        n = int(np.ceil(self.duration / dt - 1e-9))
        t = dt * np.arange(n + 1)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1)
        tau = np.clip(t - self.t[i], 0.0, None)
        sd0, u = self.sd[i], self.u[i]
        s = np.minimum(self.s[i] + sd0 * tau + 0.5 * u * tau**2, self.path.length)
        sd = np.maximum(sd0 + u * tau, 0.0)
        end = t >= self.duration
        s[end], sd[end] = self.path.length, 0.0
        u = np.where(end, 0.0, u)
        d1, d2 = self.path(s, 1), self.path(s, 2)
        q = self.path(s)
        qd = d1 * sd[:, None]
        qdd = d2 * (sd**2)[:, None] + d1 * u[:, None]
        self.sample_s = s  # the arc length of every sample (which ones lie on corner arcs)
        return Trajectory(arm, tuple(joint_names), dt, t, q, qd, qdd)


def trivial_trajectory(arm: str, q: np.ndarray, joint_names: tuple[str, ...], dt: float) -> Trajectory:
    """Two samples at rest at ``q`` (start = goal)."""
    q2 = np.vstack([q, q])
    return Trajectory(arm, tuple(joint_names), dt, np.array([0.0, dt]), q2, np.zeros_like(q2), np.zeros_like(q2))


