"""The result type every IK solver returns."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class IKStatus(enum.Enum):
    SUCCESS = "success"
    NO_SOLUTION = "no_solution"  # no start converged within the time budget
    COLLISION = "collision"  # converged, but every solution was in collision
    OUT_OF_REACH = "out_of_reach"  # the target is beyond the arm's reach (rejected before solving)


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK query.

    ``q`` is the arm's 7 joints [rad] (kinematic order) when ``status`` is SUCCESS, else the best
    attempt or None; ``position_error`` [m] and ``rotation_error`` [rad] are those of ``q`` (up to the
    target's symmetry); ``T_world_tcp`` is the alternative pose that was reached (the yaw a suction
    target got, or the flipped grasp), ``time_s`` the wall time [s] spent.
    """

    status: IKStatus
    q: np.ndarray | None
    position_error: float
    rotation_error: float
    iterations: int
    restarts: int
    time_s: float
    reason: str = ""
    T_world_tcp: np.ndarray | None = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        return self.status is IKStatus.SUCCESS
