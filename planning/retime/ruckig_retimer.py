"""Jerk-limited timing with Ruckig: point-to-point segments, whole paths through rest, online re-timing.

Ruckig computes the time-optimal jerk-limited motion between two kinematic states. With phase
synchronization a rest-to-rest motion is a straight line in joint space, so a planned polyline timed
segment by segment (stopping at each waypoint) follows exactly the segments the planner checked.
From a moving state (``q``, ``qd``, ``qdd``) Ruckig re-times on line: redirect to a new target
(:meth:`RuckigRetimer.online`) or brake to rest (:meth:`RuckigRetimer.stop`). Durations are multiples
of the control period, and every sample is checked against the limits (jerk included).
"""

from __future__ import annotations

import time

import numpy as np
import ruckig

from planning.retime.limits import ArmLimits, limit_violations
from planning.retime.result import RetimeResult
from planning.retime.toppra_retimer import trivial_trajectory
from planning.trajectory import Trajectory


class RuckigRetimer:
    """Ruckig (community version) for one arm; see the module docstring.

    Args:
        arm: the arm the trajectories are for.
        limits: the arm's (scaled) limits, jerk included.
        joint_names: the arm's joint names.
        dt: sample period [s] (1 / control rate).
        tolerance: relative slack of the final limit check.
    """

    name = "ruckig"

    def __init__(self, arm: str, limits: ArmLimits, joint_names: tuple[str, ...], dt: float, tolerance: float = 1e-3):
        self.arm, self.limits, self.joint_names, self.dt, self.tolerance = arm, limits, tuple(joint_names), dt, tolerance
        self.dof = len(joint_names)
        self.otg = ruckig.Ruckig(self.dof, dt)

    def _input(self, q0, qd0, qdd0, q1, qd1=None, velocity_interface: bool = False) -> ruckig.InputParameter:
        inp = ruckig.InputParameter(self.dof)
        inp.current_position = np.asarray(q0, float).tolist()
        inp.current_velocity = (np.zeros(self.dof) if qd0 is None else np.asarray(qd0, float)).tolist()
        inp.current_acceleration = (np.zeros(self.dof) if qdd0 is None else np.asarray(qdd0, float)).tolist()
        inp.target_position = np.asarray(q1, float).tolist()
        inp.target_velocity = (np.zeros(self.dof) if qd1 is None else np.asarray(qd1, float)).tolist()
        inp.target_acceleration = np.zeros(self.dof).tolist()
        inp.max_velocity = self.limits.velocity.tolist()
        inp.max_acceleration = self.limits.acceleration.tolist()
        inp.max_jerk = self.limits.jerk.tolist()
        inp.synchronization = ruckig.Synchronization.Phase
        inp.duration_discretization = ruckig.DurationDiscretization.Discrete
        if velocity_interface:
            inp.control_interface = ruckig.ControlInterface.Velocity
        return inp

    def _segment(self, inp: ruckig.InputParameter) -> tuple[ruckig.Trajectory | None, str]:
        traj = ruckig.Trajectory(self.dof)
        try:
            res = self.otg.calculate(inp, traj)
        except RuntimeError as e:  # Ruckig raises on invalid input (e.g. a state beyond the limits)
            return None, f"Ruckig rejected the input: {e}"
        if res not in (ruckig.Result.Working, ruckig.Result.Finished):
            return None, f"Ruckig failed: {res}"
        return traj, ""

    def _sample(self, segments: list[ruckig.Trajectory]) -> Trajectory:
        qs, qds, qdds = [], [], []
        for k, seg in enumerate(segments):
            n = int(round(seg.duration / self.dt))
            for i in range(0 if k == 0 else 1, n + 1):
                p, v, a = seg.at_time(min(i * self.dt, seg.duration))
                qs.append(p)
                qds.append(v)
                qdds.append(a)
        q, qd, qdd = np.array(qs), np.array(qds), np.array(qdds)
        t = self.dt * np.arange(len(q))
        return Trajectory(self.arm, self.joint_names, self.dt, t, q, qd, qdd)

    def _finish(self, segments: list[ruckig.Trajectory], t0: float, on_polyline: bool = False) -> RetimeResult:
        traj = self._sample(segments)
        violations = limit_violations(traj, self.limits, self.tolerance, check_jerk=True)
        if violations:
            return RetimeResult(False, None, reason=f"Ruckig trajectory breaks a limit: {violations[0]}", time_s=time.perf_counter() - t0)
        return RetimeResult(True, traj, float(sum(s.duration for s in segments)), 1.0, time_s=time.perf_counter() - t0,
                            off_polyline=np.zeros(len(traj), bool) if on_polyline else None)

    # ------------------------------------------------------------------ public
    def point_to_point(self, q0: np.ndarray, q1: np.ndarray, qd0=None, qdd0=None, qd1=None) -> RetimeResult:
        """The time-optimal jerk-limited motion from state 0 to ``q1`` (straight when both ends are at rest)."""
        t0 = time.perf_counter()
        if qd0 is None and qdd0 is None and qd1 is None and np.max(np.abs(np.asarray(q1) - np.asarray(q0))) < 1e-12:
            return RetimeResult(True, trivial_trajectory(self.arm, np.asarray(q0, float), self.joint_names, self.dt),
                                time_s=time.perf_counter() - t0)
        seg, why = self._segment(self._input(q0, qd0, qdd0, q1, qd1))
        if seg is None:
            return RetimeResult(False, None, reason=why, time_s=time.perf_counter() - t0)
        at_rest = qd0 is None and qdd0 is None and qd1 is None
        return self._finish([seg], t0, on_polyline=at_rest)

    def retime(self, waypoints: np.ndarray) -> RetimeResult:
        """Rest-to-rest segments through every waypoint (M x 7): jerk-limited and exactly on the polyline."""
        t0 = time.perf_counter()
        W = np.asarray(waypoints, float)
        keep = np.concatenate([[True], np.max(np.abs(np.diff(W, axis=0)), axis=1) > 1e-12])
        W = W[keep]
        if len(W) < 2:
            return RetimeResult(True, trivial_trajectory(self.arm, W[0], self.joint_names, self.dt), time_s=time.perf_counter() - t0)
        segments = []
        for a, b in zip(W[:-1], W[1:]):
            seg, why = self._segment(self._input(a, None, None, b))
            if seg is None:
                return RetimeResult(False, None, reason=why, time_s=time.perf_counter() - t0)
            segments.append(seg)
        return self._finish(segments, t0, on_polyline=True)

    def online(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, q_target: np.ndarray) -> RetimeResult:
        """Online re-timing: from the moving state (``q``, ``qd``, ``qdd``) to rest at ``q_target``."""
        return self.point_to_point(q, q_target, qd0=qd, qdd0=qdd, qd1=np.zeros(self.dof))

    def stop(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> RetimeResult:
        """Brake from the moving state to rest as fast as the limits allow (the path is not kept)."""
        t0 = time.perf_counter()
        seg, why = self._segment(self._input(q, qd, qdd, q, np.zeros(self.dof), velocity_interface=True))
        if seg is None:
            return RetimeResult(False, None, reason=why, time_s=time.perf_counter() - t0)
        return self._finish([seg], t0)
