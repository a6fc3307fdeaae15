"""The robot's Pinocchio model: forward kinematics, limits and self-collision, from the URDF we emit.

:class:`RobotModel` is what planning and perception use to reason about the robot; it is built from a
:class:`~robot.yumi.description.RobotDescription` (the same one MuJoCo is built from). Configurations
``q`` are full-robot vectors in Pinocchio order (left arm 7, right arm 7, then finger joints); per-arm
helpers take and return the 7 arm joints in kinematic order 1, 2, 7, 3, 4, 5, 6.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robot.yumi.description import ARMS, Arm, RobotDescription, to_urdf


@dataclass(frozen=True)
class JointLimits:
    """Per-arm joint limits, each an array of 7 in kinematic order."""

    lower: np.ndarray  # [rad]
    upper: np.ndarray  # [rad]
    velocity: np.ndarray  # [rad/s]
    acceleration: np.ndarray  # [rad/s^2]
    jerk: np.ndarray  # [rad/s^3]


def cache_dir() -> Path:
    """Where generated model files live (``$PGS_CACHE`` or ``~/.cache/pgs``)."""
    root = Path(os.environ.get("PGS_CACHE", Path.home() / ".cache" / "pgs"))
    root.mkdir(parents=True, exist_ok=True)
    return root


class RobotModel:
    """Pinocchio model + collision geometry of the YuMi with its tools."""

    def __init__(self, desc: RobotDescription):
        self.desc = desc
        self.urdf = to_urdf(desc)
        self.digest = hashlib.sha1(self.urdf.encode()).hexdigest()[:12]
        self.model: pin.Model = pin.buildModelFromXML(self.urdf)
        self.data = self.model.createData()
        self.geom_model: pin.GeometryModel = pin.buildGeomFromUrdfString(self.model, self.urdf, pin.COLLISION)
        self._q_idx = {
            arm: np.array([self.model.idx_qs[self.model.getJointId(n)] for n in desc.arm_joints[arm]]) for arm in ARMS
        }
        self._v_idx = {
            arm: np.array([self.model.idx_vs[self.model.getJointId(n)] for n in desc.arm_joints[arm]]) for arm in ARMS
        }
        self._limits = {arm: self._arm_limits(arm) for arm in ARMS}
        self._add_self_collision_pairs()
        self.geom_data = pin.GeometryData(self.geom_model)

    # ------------------------------------------------------------------ files
    def urdf_path(self) -> Path:
        """The URDF on disk (PlaCo loads files); written once per model digest."""
        path = cache_dir() / "urdf" / self.digest / "yumi.urdf"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
                f.write(self.urdf)
            os.replace(f.name, path)
        return path

    # ------------------------------------------------------------------ indexing
    @property
    def nq(self) -> int:
        return self.model.nq

    def q_indices(self, arm: Arm) -> np.ndarray:
        """Indices of the arm's 7 joints in the full configuration vector."""
        return self._q_idx[arm]

    def v_indices(self, arm: Arm) -> np.ndarray:
        return self._v_idx[arm]

    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    def compose(self, arms: dict[str, Sequence[float]], base: np.ndarray | None = None) -> np.ndarray:
        """A full configuration with the given arm joints set (others from ``base`` or neutral)."""
        q = (self.neutral() if base is None else np.array(base, dtype=float)).copy()
        for arm, qa in arms.items():
            q[self._q_idx[arm]] = np.asarray(qa, dtype=float)
        return q

    def arm_q(self, q: np.ndarray, arm: Arm) -> np.ndarray:
        return np.asarray(q)[self._q_idx[arm]]

    def joint_names(self, arm: Arm) -> tuple[str, ...]:
        return self.desc.arm_joints[arm]

    # ------------------------------------------------------------------ limits
    def _arm_limits(self, arm: Arm) -> JointLimits:
        js = [self.desc.joint(n) for n in self.desc.arm_joints[arm]]
        return JointLimits(
            lower=np.array([j.lower for j in js]),
            upper=np.array([j.upper for j in js]),
            velocity=np.array([j.velocity for j in js]),
            acceleration=np.array([j.acceleration for j in js]),
            jerk=np.array([j.jerk for j in js]),
        )

    def limits(self, arm: Arm) -> JointLimits:
        return self._limits[arm]

    def within_limits(self, q_arm: np.ndarray, arm: Arm, tol: float = 1e-9) -> bool:
        lim = self._limits[arm]
        return bool(np.all(q_arm >= lim.lower - tol) and np.all(q_arm <= lim.upper + tol))

    # ------------------------------------------------------------------ kinematics
    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            valid = ", ".join(f.name for f in self.model.frames)
            raise KeyError(f"no frame {name!r}; frames: {valid}")
        return self.model.getFrameId(name)

    def fk(self, q: np.ndarray, frame: str) -> np.ndarray:
        """``T_world_frame`` (4x4) at the full configuration ``q``."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def fk_all(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """``T_world_frame`` of every frame."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return {f.name: self.data.oMf[i].homogeneous for i, f in enumerate(self.model.frames)}

    def tcp_frame(self, arm: Arm) -> str:
        return self.desc.tools[arm].tcp_frame

    # ------------------------------------------------------------------ self-collision
    def _link_of_geometry(self, gobj) -> str:
        return self.model.frames[gobj.parentFrame].name

    def _add_self_collision_pairs(self) -> None:
        """Geometry pairs checked for self-collision: see ``RobotDescription.self_collision_excluded``."""
        gm = self.geom_model
        links = [self._link_of_geometry(g) for g in gm.geometryObjects]
        for i in range(len(links)):
            for k in range(i + 1, len(links)):
                if not self.desc.self_collision_excluded(links[i], links[k]):
                    gm.addCollisionPair(pin.CollisionPair(i, k))

    def self_collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Pairs of links in collision at ``q`` (empty when collision-free)."""
        pin.computeCollisions(self.model, self.data, self.geom_model, self.geom_data, np.asarray(q, float), False)
        hits = set()
        for k, res in enumerate(self.geom_data.collisionResults):
            if res.isCollision():
                pair = self.geom_model.collisionPairs[k]
                a = self._link_of_geometry(self.geom_model.geometryObjects[pair.first])
                b = self._link_of_geometry(self.geom_model.geometryObjects[pair.second])
                hits.add(tuple(sorted((a, b))))
        return sorted(hits)

    def in_self_collision(self, q: np.ndarray) -> bool:
        return bool(
            pin.computeCollisions(self.model, self.data, self.geom_model, self.geom_data, np.asarray(q, float), True)
        )
