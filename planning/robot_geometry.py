"""The robot's collision shapes as coal primitives, placed on the Pinocchio model's frames.

:func:`robot_geometries` turns every :class:`~robot.yumi.description.Shape` of the description into a
``pin.GeometryObject`` (capsules stay capsules, unlike the URDF which has none), so the planner's
checks and the MuJoCo world use the same primitives. :class:`ShapeSet` holds the same shapes as
numpy arrays for vectorized queries (dropping the robot's own points from a point cloud).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from robot.model import RobotModel
from robot.yumi.description import Shape


@dataclass(frozen=True)
class RobotGeometry:
    """One robot shape: its geometry name, link, arm (None for the body) and the shape itself."""

    name: str
    link: str
    arm: str | None
    shape: Shape


def coal_shape(shape: Shape, grow: float = 0.0) -> coal.CollisionGeometry:
    """The coal primitive of a description shape, every surface moved out by ``grow`` [m]."""
    if shape.kind == "box":
        return coal.Box(*(2.0 * (np.asarray(shape.size) + grow)))
    r, h = shape.size
    if shape.kind == "capsule":
        return coal.Capsule(r + grow, 2.0 * h)
    return coal.Cylinder(r + grow, 2.0 * (h + grow))


def robot_shapes(robot: RobotModel) -> list[RobotGeometry]:
    """Every collision shape of the robot, in description order."""
    out = []
    for link in robot.desc.links:
        for k, shape in enumerate(link.shapes):
            out.append(RobotGeometry(f"{link.name}/{k}", link.name, link.arm, shape))
    return out


def add_robot_geometries(robot: RobotModel, gm: pin.GeometryModel, shapes: list[RobotGeometry]) -> list[int]:
    """Add ``shapes`` to ``gm`` on their links' frames; returns their geometry ids."""
    ids = []
    for rg in shapes:
        fid = robot.frame_id(rg.link)
        frame = robot.model.frames[fid]
        placement = frame.placement * pin.SE3(rg.shape.T_link_shape)
        obj = pin.GeometryObject(rg.name, frame.parentJoint, fid, placement, coal_shape(rg.shape))
        ids.append(gm.addGeometryObject(obj))
    return ids


#: corners of a box shape in units of its half extents
_BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


class ShapeSet:
    """The robot's shapes as segments with radii (capsules, cylinders) and oriented boxes, for numpy queries."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.shapes = robot_shapes(robot)
        self._frame_ids = [robot.frame_id(s.link) for s in self.shapes]
        self._data = robot.model.createData()

    def world_poses(self, q: np.ndarray) -> list[np.ndarray]:
        """``T_world_shape`` of every shape at the full configuration ``q``."""
        pin.framesForwardKinematics(self.robot.model, self._data, np.asarray(q, float))
        return [self._data.oMf[f].homogeneous @ s.shape.T_link_shape for f, s in zip(self._frame_ids, self.shapes)]

    def lowest_z(self, q: np.ndarray, arm: str) -> float:
        """[m] world height of the lowest point of ``arm``'s shapes at the full configuration ``q``."""
        low = np.inf
        for T, rg in zip(self.world_poses(q), self.shapes):
            if rg.arm != arm:
                continue
            if rg.shape.kind == "box":
                low = min(low, float(np.min((_BOX_CORNERS * np.asarray(rg.shape.size)) @ T[2, :3] + T[2, 3])))
            else:  # cylinder or capsule along its z: the ends, less the radius
                r, h = rg.shape.size
                low = min(low, float(T[2, 3] - abs(T[2, 2]) * h - r))
        return low

    def near_mask(self, points: np.ndarray, q: np.ndarray, margin: float) -> np.ndarray:
        """(N,) True for the points within ``margin`` [m] of any robot shape at ``q``."""
        pts = np.asarray(points, float)
        near = np.zeros(len(pts), bool)
        for T, rg in zip(self.world_poses(q), self.shapes):
            local = (pts - T[:3, 3]) @ T[:3, :3]
            if rg.shape.kind == "box":
                near |= np.all(np.abs(local) <= np.asarray(rg.shape.size) + margin, axis=1)
                continue
            r, h = rg.shape.size
            z = np.clip(local[:, 2], -h, h)
            d2 = local[:, 0] ** 2 + local[:, 1] ** 2 + (local[:, 2] - z) ** 2
            near |= d2 <= (r + margin) ** 2
        return near
