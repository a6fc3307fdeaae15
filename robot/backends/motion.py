"""Following one arm's trajectory: the reference at any time, motion supervision, controlled stops.

A :class:`MotionFollower` is what both backends run per arm. It turns a
:class:`~planning.trajectory.Trajectory` into a reference ``(q, qd, qdd)`` at the backend's clock,
tracks the measured error, decides when the motion is done (within tolerance after the last sample)
or failed (blocked: the error exceeded the collision threshold, or it never settled; the arm then
backs off along its path), and on
:meth:`MotionFollower.stop` brakes to rest with a jerk-limited Ruckig profile inside the joint limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

from planning.trajectory import Trajectory
from robot.backends.state import MotionPhase, MotionStatus


class BackendError(RuntimeError):
    """A backend was used wrongly (a bug in the caller): busy arm, bad trajectory, unknown arm."""


@dataclass(frozen=True)
class ArmLimits:
    """Per-joint limits of one arm (7 each): position [rad], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


class _TrajectoryReference:
    """Linear interpolation of a trajectory's samples, on a clock starting at 0."""

    def __init__(self, traj: Trajectory):
        self.t = np.asarray(traj.t, dtype=float) - float(traj.t[0])
        self.q, self.qd, self.qdd = (np.asarray(a, dtype=float) for a in (traj.q, traj.qd, traj.qdd))
        self.duration = float(self.t[-1])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t >= self.duration or len(self.t) == 1:
            return self.q[-1].copy(), np.zeros(self.q.shape[1]), np.zeros(self.q.shape[1])
        if t <= 0.0:
            return self.q[0].copy(), self.qd[0].copy(), self.qdd[0].copy()
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        return tuple((1.0 - a) * x[i] + a * x[i + 1] for x in (self.q, self.qd, self.qdd))  # type: ignore[return-value]


class _BrakeReference:
    """A time-optimal, jerk-limited stop from a moving reference state to rest (Ruckig, velocity interface)."""

    def __init__(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, limits: ArmLimits):
        n = len(q)
        inp = ruckig.InputParameter(n)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.current_position = list(q)
        inp.current_velocity = list(np.clip(qd, -limits.velocity, limits.velocity))
        inp.current_acceleration = list(np.clip(qdd, -limits.acceleration, limits.acceleration))
        inp.target_velocity = [0.0] * n
        inp.target_acceleration = [0.0] * n
        inp.max_velocity = list(limits.velocity)
        inp.max_acceleration = list(limits.acceleration)
        inp.max_jerk = list(limits.jerk)
        self._traj = ruckig.Trajectory(n)
        result = ruckig.Ruckig(n).calculate(inp, self._traj)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise BackendError(f"braking profile failed ({result})")  # limits are positive: a bug
        self.duration = float(self._traj.duration)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = self._traj.at_time(min(max(t, 0.0), self.duration))
        if t >= self.duration:
            v, a = [0.0] * len(p), [0.0] * len(p)
        return np.asarray(p), np.asarray(v), np.asarray(a)


class MotionFollower:
    """The reference and supervision of one arm (see the module docstring).

    Args:
        arm: ``left`` or ``right``.
        joint_names: the arm's 7 joints in kinematic order (a trajectory must name the same).
        q_hold: the joint positions [rad] held before any motion.
        limits: the arm's joint limits (for braking).
        tracking: ``cfg.control.tracking``.
    """

    def __init__(self, arm: str, joint_names: tuple[str, ...], q_hold: np.ndarray, limits: ArmLimits, tracking):
        self.arm = arm
        self.joint_names = tuple(joint_names)
        self.limits = limits
        self.tol = tracking
        self._ref: _TrajectoryReference | _BrakeReference | None = None
        self._q_hold = np.asarray(q_hold, dtype=float).copy()
        self._phase = MotionPhase.IDLE
        self._t0 = 0.0
        self._t_stop = 0.0
        self._duration = 0.0
        self._t_end_ref = 0.0  # when the current reference's last sample is reached
        self._max_joint_err = 0.0
        self._max_tcp_err = 0.0
        self._tcp_err = 0.0
        self._reason = ""
        self._blocked = False
        self._last_progress = 0.0
        self._t_finish: float | None = None

    # ------------------------------------------------------------------ commands
    @property
    def busy(self) -> bool:
        return self._phase in (MotionPhase.RUNNING, MotionPhase.SETTLING, MotionPhase.STOPPING)

    @property
    def phase(self) -> MotionPhase:
        return self._phase

    def start(self, traj: Trajectory, t_now: float, q_now: np.ndarray) -> None:
        if self._phase in (MotionPhase.RUNNING, MotionPhase.SETTLING, MotionPhase.STOPPING):
            raise BackendError(f"arm {self.arm} is busy ({self._phase.value}); stop() it or wait until it is done")
        if traj.arm != self.arm:
            raise BackendError(f"trajectory is for arm {traj.arm!r}, not {self.arm!r}")
        if tuple(traj.joint_names) != self.joint_names:
            raise BackendError(f"trajectory joints {list(traj.joint_names)} differ from arm {self.arm}'s {list(self.joint_names)}")
        q0 = np.asarray(traj.q[0], dtype=float)
        gap = float(np.max(np.abs(q0 - q_now)))
        if gap > self.tol.start_tolerance_rad:
            raise BackendError(f"trajectory starts {gap:.4f} rad from arm {self.arm}'s joint positions "
                               f"(tolerance {self.tol.start_tolerance_rad} rad)")
        lo, hi = self.limits.lower - 1e-6, self.limits.upper + 1e-6
        if np.any(traj.q < lo) or np.any(traj.q > hi):
            raise BackendError(f"trajectory leaves arm {self.arm}'s joint limits")
        self._ref = _TrajectoryReference(traj)
        self._phase = MotionPhase.RUNNING
        self._t0 = t_now
        self._duration = self._ref.duration
        self._t_end_ref = t_now + self._ref.duration
        self._max_joint_err = self._max_tcp_err = self._tcp_err = 0.0
        self._reason = ""
        self._blocked = False
        self._last_progress = 0.0
        self._t_finish = None

    def stop(self, t_now: float) -> None:
        """Brake to rest from the current reference (no-op when not moving)."""
        if self._phase not in (MotionPhase.RUNNING, MotionPhase.SETTLING):
            return
        q, qd, qdd = self.reference(t_now)
        self._last_progress = 1.0 if self._duration <= 0 else min(max((t_now - self._t0) / self._duration, 0.0), 1.0)
        self._ref = _BrakeReference(q, qd, qdd, self.limits)
        self._phase = MotionPhase.STOPPING
        self._t_stop = t_now
        self._t_end_ref = t_now + self._ref.duration
        self._reason = "stopped on request"

    def hold(self, q: np.ndarray) -> None:
        """Hold ``q`` from now on (after a teleport, or when supervision stopped the arm)."""
        self._ref = None
        self._q_hold = np.asarray(q, dtype=float).copy()

    # ------------------------------------------------------------------ reference
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` the servos should follow at time ``t`` [s]."""
        if self._ref is None:
            z = np.zeros_like(self._q_hold)
            return self._q_hold.copy(), z, z.copy()
        t_rel = t - (self._t_stop if self._phase is MotionPhase.STOPPING or self._phase is MotionPhase.STOPPED else self._t0)
        return self._ref.sample(t_rel)

    # ------------------------------------------------------------------ supervision
    def update(self, t: float, q: np.ndarray, qd: np.ndarray, tcp_error_m: float, tune: float = 1.0) -> None:
        """Feed the measured state at time ``t``; advances the phase. ``tune`` scales the joint error that
        stops the arm (``collision_error_rad``; ABB's motion-supervision tune value): above 1 while
        the tool holds an object whose load the servos' feed-forward does not know."""
        if self._phase not in (MotionPhase.RUNNING, MotionPhase.SETTLING, MotionPhase.STOPPING):
            return
        q_ref, _, _ = self.reference(t)
        err = float(np.max(np.abs(q - q_ref)))
        self._max_joint_err = max(self._max_joint_err, err)
        self._tcp_err = tcp_error_m
        self._max_tcp_err = max(self._max_tcp_err, tcp_error_m)
        limit = self.tol.collision_error_rad * tune
        if err > limit:
            self._fail(t, q, q_ref, f"blocked: joint error {err:.3f} rad exceeded {limit:.3g} rad (collision?)", blocked=True)
            return
        if t < self._t_end_ref - 1e-12:
            return
        if self._phase is MotionPhase.RUNNING:
            self._phase = MotionPhase.SETTLING
        settled = err <= self.tol.settle_tolerance_rad and float(np.max(np.abs(qd))) <= self.tol.settle_speed_rad_s
        if settled:
            self._phase = MotionPhase.STOPPED if self._phase is MotionPhase.STOPPING else MotionPhase.DONE
            self._q_hold = q_ref
            self._ref = None
            self._t_finish = t
        elif t - self._t_end_ref > self.tol.settle_timeout_s:
            self._fail(t, q, q_ref, f"did not settle: joint error {err:.4f} rad {self.tol.settle_timeout_s} s after the last sample")

    def _fail(self, t: float, q: np.ndarray, q_ref: np.ndarray, reason: str, blocked: bool = False) -> None:
        """Stop and back off along the path by ``backoff_s`` of its time (as ABB's motion supervision
        reverses a little after a collision), so whatever blocked the arm is not left pressed."""
        if self._phase is not MotionPhase.STOPPING:
            self._last_progress = 1.0 if self._duration <= 0 else min(max((t - self._t0) / self._duration, 0.0), 1.0)
        t_rel = min(t, self._t_end_ref) - (self._t_stop if self._phase is MotionPhase.STOPPING else self._t0)
        q_back = self._ref.sample(max(0.0, t_rel - self.tol.backoff_s))[0] if self._ref is not None else q
        self._phase = MotionPhase.FAILED
        self._reason = reason
        self._blocked = blocked
        self._t_finish = t
        self.hold(np.clip(q_back, self.limits.lower, self.limits.upper))

    def status(self, t: float) -> MotionStatus:
        if self._phase is MotionPhase.IDLE:
            return MotionStatus(self.arm, self._phase)
        elapsed = (t if self._t_finish is None else self._t_finish) - self._t0
        if self._phase in (MotionPhase.RUNNING, MotionPhase.SETTLING):
            progress = 1.0 if self._duration <= 0 else min(max(elapsed / self._duration, 0.0), 1.0)
            self._last_progress = progress
        elif self._phase is MotionPhase.DONE:
            progress = 1.0
        else:
            progress = self._last_progress
        return MotionStatus(self.arm, self._phase, progress, elapsed, self._duration, self._max_joint_err,
                            self._max_tcp_err, self._tcp_err, self._reason, self._blocked)
