"""Greedy non-maximum suppression of tool poses: keep the best, drop what is near it in place and turn.

Two poses are near when their origins are closer than ``distance`` [m] and their rotations differ by
less than ``angle`` [rad]. A parallel-jaw gripper is the same grasp after a half turn about its
approach axis (the fingers swap), so with ``symmetric_z`` the angle is the smaller of the two.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from perception.geometry import rotation_angles

#: A half turn about z: R @ RZ_PI is the same gripper pose with the fingers swapped.
RZ_PI = np.diag([-1.0, -1.0, 1.0])


def pose_nms(
    T: np.ndarray,
    scores: np.ndarray,
    distance: float,
    angle: float | None,
    symmetric_z: bool = False,
    max_keep: int | None = None,
    z_axis_only: bool = False,
) -> np.ndarray:
    """Indices of the kept poses, best score first.

    Args:
        T: poses (N, 4, 4) in one frame.
        scores: (N,), higher is better.
        distance: suppression radius [m] of the origins.
        angle: suppression angle [rad]; None suppresses on distance alone.
        symmetric_z: the tool is symmetric under a half turn about its z axis (a parallel gripper).
        max_keep: stop after keeping this many.
        z_axis_only: compare only the z axes (a suction cup, round about its approach axis).
    """
    T = np.asarray(T, dtype=float)
    scores = np.asarray(scores, dtype=float)
    n = len(scores)
    if n == 0:
        return np.zeros(0, dtype=int)
    order = np.argsort(-scores, kind="stable")
    if distance <= 0.0:
        return order[:max_keep] if max_keep else order
    tree = cKDTree(T[:, :3, 3])
    R = T[:, :3, :3]
    suppressed = np.zeros(n, dtype=bool)
    keep: list[int] = []
    for i in order:
        if suppressed[i]:
            continue
        keep.append(int(i))
        if max_keep is not None and len(keep) >= max_keep:
            break
        nb = np.asarray(tree.query_ball_point(T[i, :3, 3], distance), dtype=int)
        nb = nb[~suppressed[nb]]
        if angle is None:
            near = nb
        elif z_axis_only:
            cos = R[nb, :, 2] @ R[i, :, 2]
            near = nb[np.arccos(np.clip(cos, -1.0, 1.0)) < angle]
        else:
            ang = rotation_angles(R[i][None], R[nb])
            if symmetric_z:
                ang = np.minimum(ang, rotation_angles((R[i] @ RZ_PI)[None], R[nb]))
            near = nb[ang < angle]
        suppressed[near] = True
    return np.asarray(keep, dtype=int)
