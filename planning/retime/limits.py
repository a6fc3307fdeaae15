"""The joint limits a trajectory must respect, and the check every returned trajectory passes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from executive.config import LimitsConfig
from planning.trajectory import Trajectory
from robot.model import RobotModel
from robot.yumi.description import Arm


@dataclass(frozen=True)
class ArmLimits:
    """Per-joint limits of one arm (7 each, kinematic order): the robot's, scaled by ``limits:`` in the config."""

    lower: np.ndarray  # [rad]
    upper: np.ndarray  # [rad]
    velocity: np.ndarray  # [rad/s]
    acceleration: np.ndarray  # [rad/s^2]
    jerk: np.ndarray  # [rad/s^3]

    @classmethod
    def of(cls, robot: RobotModel, arm: Arm, scales: LimitsConfig) -> "ArmLimits":
        lim = robot.limits(arm)
        return cls(lim.lower.copy(), lim.upper.copy(), lim.velocity * scales.velocity_scale,
                   lim.acceleration * scales.acceleration_scale, lim.jerk * scales.jerk_scale)

    def scaled(self, factor: float, velocity_factor: float | None = None) -> "ArmLimits":
        """Velocity, acceleration and jerk limits times ``factor``, the velocity limits times
        ``velocity_factor`` instead when given (positions unchanged)."""
        v = factor if velocity_factor is None else velocity_factor
        return ArmLimits(self.lower, self.upper, self.velocity * v, self.acceleration * factor, self.jerk * factor)


def limit_violations(traj: Trajectory, limits: ArmLimits, tolerance: float, check_jerk: bool = False) -> list[str]:
    """Every limit a sampled trajectory breaks (empty when it respects them all).

    Positions must stay within the joint range (to 1e-6 rad), ``|qd|`` and ``|qdd|`` (and with
    ``check_jerk`` the finite-difference jerk) within the limits times ``1 + tolerance``.
    """
    out = []
    q, qd, qdd = traj.q, traj.qd, traj.qdd
    names = traj.joint_names
    lo = q < limits.lower - 1e-6
    hi = q > limits.upper + 1e-6
    for k in np.flatnonzero(np.any(lo | hi, axis=0)):
        out.append(f"{names[k]} leaves its range [{limits.lower[k]:.3f}, {limits.upper[k]:.3f}] rad")
    slack = 1.0 + tolerance
    for label, values, lim, unit in (("velocity", qd, limits.velocity, "rad/s"), ("acceleration", qdd, limits.acceleration, "rad/s^2")):
        ratio = np.max(np.abs(values), axis=0) / lim if len(values) else np.zeros(len(names))
        for k in np.flatnonzero(ratio > slack):
            out.append(f"{names[k]} {label} {ratio[k] * lim[k]:.3f} {unit} exceeds {lim[k]:.3f}")
    if check_jerk and len(qdd) > 2:
        jerk = np.diff(qdd, axis=0) / traj.dt
        ratio = np.max(np.abs(jerk), axis=0) / limits.jerk
        for k in np.flatnonzero(ratio > slack):
            out.append(f"{names[k]} jerk {ratio[k] * limits.jerk[k]:.1f} rad/s^3 exceeds {limits.jerk[k]:.1f}")
    return out
