"""Rigid-transform helpers shared by every layer.

Conventions (see INTERFACES.md): ``rpy`` is extrinsic X-Y-Z, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``;
quaternions are ``[w, x, y, z]``; a homogeneous transform ``T_a_b`` maps coordinates in frame ``b``
to frame ``a``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation


def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Rotation matrix of extrinsic roll-pitch-yaw [rad] (R = Rz Ry Rx)."""
    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Extrinsic roll-pitch-yaw [rad] of a rotation matrix (at gimbal lock, yaw is set to 0)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(np.asarray(R, dtype=float)).as_euler("xyz")


def quat_wxyz_to_matrix(q: Sequence[float]) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def make_T(R: np.ndarray | None = None, p: Sequence[float] | None = None) -> np.ndarray:
    """Homogeneous 4x4 transform from a rotation matrix and a translation [m]."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = np.asarray(p, dtype=float)
    return T


def T_from_xyz_rpy(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    return make_T(rpy_to_matrix(rpy), xyz)


def T_inv(T: np.ndarray) -> np.ndarray:
    R, p = T[:3, :3], T[:3, 3]
    return make_T(R.T, -R.T @ p)


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix (the geodesic distance to identity)."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def pose_to_T(pose: Mapping) -> np.ndarray:
    """A file pose ``{xyz, rpy}`` or ``{xyz, quat: [w,x,y,z]}`` as a 4x4 transform."""
    xyz = pose["xyz"]
    if "quat" in pose:
        return make_T(quat_wxyz_to_matrix(pose["quat"]), xyz)
    return T_from_xyz_rpy(xyz, pose.get("rpy", (0.0, 0.0, 0.0)))


def T_to_pose(T: np.ndarray) -> dict:
    """A 4x4 transform as a file pose ``{xyz, rpy}`` (plain lists, rounded to 1e-6)."""
    return {
        "xyz": [round(float(v), 6) for v in T[:3, 3]],
        "rpy": [round(float(v), 6) for v in matrix_to_rpy(T[:3, :3])],
    }
