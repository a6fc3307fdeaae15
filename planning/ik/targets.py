"""Tool-aware IK targets: the poses a tool can take for the same grasp or suction.

A parallel-jaw grasp is the same grasp turned 180 deg about the approach axis (the fingers swap), so a
gripper target has two alternatives (:attr:`Symmetry.FLIP`); a suction cup is round, so a suction target
is free about the cup normal (:attr:`Symmetry.FREE`): any yaw about the tool z will do. IK solvers try
the alternative nearest to the current tool orientation first and the others before failing.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from robot.transforms import T_to_pose, rot_z, rotation_angle

ROT_Z_PI = np.diag([-1.0, -1.0, 1.0])


class Symmetry(enum.Enum):
    NONE = "none"  # the exact pose
    FLIP = "flip"  # the pose or the pose turned 180 deg about its z (gripper)
    FREE = "free"  # any rotation about its z (suction)


def tool_symmetry(tool_kind: str) -> Symmetry:
    """The symmetry of a tool: ``gripper`` -> FLIP, ``suction`` -> FREE."""
    if tool_kind == "gripper":
        return Symmetry.FLIP
    if tool_kind == "suction":
        return Symmetry.FREE
    raise ValueError(f"unknown tool kind {tool_kind!r} (valid: gripper, suction)")


def nearest_yaw(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``R_target @ Rz(psi)`` with the yaw ``psi`` that brings it closest to ``R``."""
    M = R_target.T @ R
    psi = np.arctan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])
    return R_target @ rot_z(psi)


@dataclass(frozen=True)
class Goal:
    """One alternative an IK solver descends toward: a pose, optionally free about its z axis."""

    T_world_tcp: np.ndarray = field(repr=False)
    free_yaw: bool = False

    def rotation_for(self, R_current: np.ndarray) -> np.ndarray:
        """The target rotation to use at the current tool rotation (yaw-adjusted when free)."""
        R = self.T_world_tcp[:3, :3]
        return nearest_yaw(R, R_current) if self.free_yaw else R


@dataclass(frozen=True)
class ToolTarget:
    """A TCP pose ``T_world_tcp`` (4x4, world) and the tool's symmetry about its z (approach) axis."""

    T_world_tcp: np.ndarray = field(repr=False)
    symmetry: Symmetry = Symmetry.NONE

    def __repr__(self) -> str:
        return f"ToolTarget(pose={T_to_pose(self.T_world_tcp)}, symmetry={self.symmetry.value})"

    @property
    def position(self) -> np.ndarray:
        return self.T_world_tcp[:3, 3]

    @property
    def approach(self) -> np.ndarray:
        """The tool z axis in world (unit)."""
        return self.T_world_tcp[:3, 2]

    def goals(self, R_reference: np.ndarray | None = None) -> list[Goal]:
        """The alternatives, nearest to ``R_reference`` (the tool's current rotation) first."""
        T = np.asarray(self.T_world_tcp, float)
        if self.symmetry is Symmetry.FREE:
            return [Goal(T, free_yaw=True)]
        if self.symmetry is Symmetry.NONE:
            return [Goal(T)]
        flipped = T.copy()
        flipped[:3, :3] = T[:3, :3] @ ROT_Z_PI
        goals = [Goal(T), Goal(flipped)]
        if R_reference is not None and rotation_angle(R_reference.T @ flipped[:3, :3]) < rotation_angle(R_reference.T @ T[:3, :3]):
            goals.reverse()
        return goals

    def errors(self, T_world_tcp: np.ndarray) -> tuple[float, float]:
        """Position [m] and rotation [rad] error of a tool pose, up to the symmetry."""
        T = np.asarray(T_world_tcp, float)
        pos = float(np.linalg.norm(T[:3, 3] - self.position))
        rot = min(rotation_angle(T[:3, :3].T @ g.rotation_for(T[:3, :3])) for g in self.goals())
        return pos, rot

    def with_position(self, p: np.ndarray) -> "ToolTarget":
        T = np.array(self.T_world_tcp, dtype=float)
        T[:3, 3] = p
        return ToolTarget(T, self.symmetry)


def as_target(target, default: Symmetry) -> ToolTarget:
    """A :class:`ToolTarget` from a 4x4 pose (taking ``default`` symmetry) or a ToolTarget (kept)."""
    if isinstance(target, ToolTarget):
        return target
    T = np.asarray(target, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"a tool target is a 4x4 pose, got shape {T.shape}")
    return ToolTarget(T, default)
