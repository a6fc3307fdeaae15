"""Timing: joint paths become trajectories sampled at the control rate within the joint limits.

:class:`ToppraRetimer` is time-optimal along a path (velocity and acceleration limits, corners rounded
within a bound); :class:`RuckigRetimer` is jerk-limited, exact on the polyline (it rests at each
waypoint) and re-times on line from a moving state. :func:`make_retimer` builds the one
``planning.timing.retimer`` names with the arm's limits scaled by ``limits:``.
"""

from __future__ import annotations

from executive.config import PgsConfig
from planning.retime.limits import ArmLimits, limit_violations
from planning.retime.result import RetimeResult
from planning.retime.ruckig_retimer import RuckigRetimer
from planning.retime.toppra_retimer import ToppraRetimer
from robot.model import RobotModel
from robot.yumi.description import Arm

RETIMERS = ("toppra", "ruckig")


def make_retimer(cfg: PgsConfig, robot: RobotModel, arm: Arm, name: str | None = None,
                 speed: float = 1.0, velocity: float | None = None) -> ToppraRetimer | RuckigRetimer:
    """The retimer ``name`` (default ``cfg.planning.timing.retimer``) for ``arm``, its velocity,
    acceleration and jerk limits times ``speed`` (in (0, 1]) on top of the config's scales; with
    ``velocity`` (in (0, 1]) the velocity limits are times that instead (a held object feels the
    accelerations, not the cruise)."""
    name = name or cfg.planning.timing.retimer
    for label, value in (("speed", speed), ("velocity", speed if velocity is None else velocity)):
        if not 0.0 < value <= 1.0:
            raise ValueError(f"{label} must be in (0, 1], got {value}")
    limits = ArmLimits.of(robot, arm, cfg.limits).scaled(speed, velocity)
    names = robot.joint_names(arm)
    dt = 1.0 / cfg.sim.control_rate_hz
    t = cfg.planning.timing
    if name == "toppra":
        return ToppraRetimer(arm, limits, names, dt, t.gridpoints, t.limit_margin, t.max_deviation, cfg.limits.tolerance)
    if name == "ruckig":
        return RuckigRetimer(arm, limits, names, dt, cfg.limits.tolerance)
    raise ValueError(f"unknown retimer {name!r} (valid: {', '.join(RETIMERS)})")


__all__ = ["ArmLimits", "RetimeResult", "RuckigRetimer", "ToppraRetimer", "limit_violations", "make_retimer"]
