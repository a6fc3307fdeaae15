"""Bin-based classification + residual regression of grasp and suction parameters (the paper, Sec. III-A).

A scalar ``v`` in a range starting at ``start`` with bins of size ``delta`` is encoded as the bin index
``b = floor((v - start) / delta)`` and the normalized residual ``r = (v - start - b * delta) / delta``
in [0, 1]; decoding is ``v = start + (b + r) * delta``. Grasp centre offsets are relative to the
interest point (the point that predicts them), so their range is ``[-S, S]``.

Angle parameters (all in the world frame, radians), for a TCP pose whose z axis is the approach
direction (out of the tool, into the object) and, for the gripper, whose y axis is the closing
direction:

- ``u = -z`` is the direction from the object back toward the tool. Elevation ``theta2`` in [0, pi/2]
  is the angle of ``u`` above the table plane (pi/2: a top-down pick), azimuth ``theta1`` in [0, 2 pi)
  the angle of its horizontal projection from world x. An approach from below the table plane is
  clipped to theta2 = 0; for a vertical approach theta1 is 0 by convention.
- ``theta3`` in [-pi, pi) is the angle, from world x, of the closing axis y projected onto the
  world x-y plane. Decoding picks the unit y orthogonal to z whose horizontal projection has exactly
  that direction. A parallel-jaw grasp turned by pi about z is the same grasp; with ``symmetric``
  the encoder folds theta3 into [-pi/2, pi/2).
- Suction: z is the approach along the inward surface normal; the pose is free about z, so theta3
  is whatever yaw the label chose (see :func:`canonical_suction_yaw`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
_EPS = 1e-9

GRASP_PARAMS = ("x", "y", "z", "width", "theta1", "theta2", "theta3")
SUCTION_PARAMS = ("theta1", "theta2", "theta3")


# ------------------------------------------------------------------------------------------------
# Scalar bin coding
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BinCoder:
    """Bin + residual coding of one scalar parameter over ``[start, start + num_bins * delta]``.

    ``periodic`` parameters (angles over a full turn) wrap into the range; others are clipped to it
    (a value at the top edge falls into the last bin with residual 1).
    """

    name: str
    start: float
    delta: float
    num_bins: int
    periodic: bool = False

    def __post_init__(self):
        if self.num_bins < 1 or not self.delta > 0:
            raise ValueError(f"{self.name}: needs num_bins >= 1 and delta > 0, got {self.num_bins}, {self.delta}")

    @property
    def stop(self) -> float:
        return self.start + self.num_bins * self.delta

    def wrap(self, values: np.ndarray) -> np.ndarray:
        """Values moved into the coder's range (wrapped if periodic, else clipped)."""
        v = np.asarray(values, dtype=np.float64)
        if self.periodic:
            span = self.stop - self.start
            return self.start + np.mod(v - self.start, span)
        return np.clip(v, self.start, self.stop)

    def encode(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(bin index int64, residual float32 in [0, 1]) of each value."""
        t = (self.wrap(values) - self.start) / self.delta
        b = np.clip(np.floor(t), 0, self.num_bins - 1)
        res = t - b
        if self.periodic:  # a value that rounds to the top of the turn is the bottom of bin 0
            res = np.where(res >= 1.0, 0.0, res)
            b = np.where(t >= self.num_bins, 0, b)
        return b.astype(np.int64), res.astype(np.float32)

    def decode(self, bins: np.ndarray, residuals: np.ndarray) -> np.ndarray:
        """Values [parameter unit] of bin indices and residuals (residuals need not be in [0, 1])."""
        v = self.start + (np.asarray(bins, dtype=np.float64) + np.asarray(residuals, dtype=np.float64)) * self.delta
        return self.wrap(v) if self.periodic else v


@dataclass(frozen=True)
class PrehensileCoding:
    """The coders of the grasp parameters (x, y, z, width, theta1..3) and the suction ones (theta1..3)."""

    grasp: tuple[BinCoder, ...]
    suction: tuple[BinCoder, ...]
    grasp_symmetric: bool

    @classmethod
    def from_config(cls, bins_cfg) -> "PrehensileCoding":
        s = bins_cfg.center_range_m
        centre = [BinCoder(a, -s, 2 * s / bins_cfg.center_bins, bins_cfg.center_bins) for a in ("x", "y", "z")]
        w0, w1 = bins_cfg.width_range_m
        width = BinCoder("width", w0, (w1 - w0) / bins_cfg.width_bins, bins_cfg.width_bins)
        angles = angle_coders(bins_cfg.theta1_bins, bins_cfg.theta2_bins, bins_cfg.theta3_bins)
        return cls(grasp=(*centre, width, *angles), suction=angles, grasp_symmetric=bins_cfg.grasp_symmetric)

    def grasp_bins(self) -> tuple[int, ...]:
        return tuple(c.num_bins for c in self.grasp)

    def suction_bins(self) -> tuple[int, ...]:
        return tuple(c.num_bins for c in self.suction)


def angle_coders(theta1_bins: int, theta2_bins: int, theta3_bins: int) -> tuple[BinCoder, BinCoder, BinCoder]:
    """Coders of azimuth [0, 2 pi), elevation [0, pi/2] and in-plane rotation [-pi, pi)."""
    return (
        BinCoder("theta1", 0.0, TWO_PI / theta1_bins, theta1_bins, periodic=True),
        BinCoder("theta2", 0.0, (math.pi / 2) / theta2_bins, theta2_bins),
        BinCoder("theta3", -math.pi, TWO_PI / theta3_bins, theta3_bins, periodic=True),
    )


def encode_params(coders: tuple[BinCoder, ...], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, P) values -> (N, P) bin indices and (N, P) residuals, one column per coder."""
    values = np.asarray(values, dtype=np.float64).reshape(-1, len(coders))
    out = [c.encode(values[:, i]) for i, c in enumerate(coders)]
    return np.stack([b for b, _ in out], axis=1), np.stack([r for _, r in out], axis=1)


def decode_params(coders: tuple[BinCoder, ...], bins: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """(N, P) bin indices and residuals -> (N, P) values."""
    bins = np.asarray(bins).reshape(-1, len(coders))
    residuals = np.asarray(residuals).reshape(-1, len(coders))
    return np.stack([c.decode(bins[:, i], residuals[:, i]) for i, c in enumerate(coders)], axis=1)


# ------------------------------------------------------------------------------------------------
# Pose <-> angle parameters
# ------------------------------------------------------------------------------------------------
def approach_from_angles(theta1: np.ndarray, theta2: np.ndarray) -> np.ndarray:
    """(..., 3) unit approach directions z (pointing into the object) of azimuth/elevation [rad]."""
    theta1, theta2 = np.asarray(theta1, dtype=np.float64), np.asarray(theta2, dtype=np.float64)
    c2 = np.cos(theta2)
    u = np.stack([c2 * np.cos(theta1), c2 * np.sin(theta1), np.sin(theta2)], axis=-1)
    return -u


def angles_from_approach(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta1 in [0, 2 pi), theta2 in [0, pi/2]) [rad] of (..., 3) approach directions (normalized here)."""
    u = -np.asarray(z, dtype=np.float64)
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), _EPS)
    horiz = np.hypot(u[..., 0], u[..., 1])
    theta2 = np.arctan2(np.maximum(u[..., 2], 0.0), horiz)
    theta1 = np.where(horiz > 1e-9, np.mod(np.arctan2(u[..., 1], u[..., 0]), TWO_PI), 0.0)
    return theta1, theta2


def closing_axis_from_angle(z: np.ndarray, theta3: np.ndarray) -> np.ndarray:
    """(..., 3) unit closing axes y, orthogonal to the approach z, whose x-y projection points at theta3.

    With ``c = (cos theta3, sin theta3, 0)`` and ``s = -z_z`` (>= 0 for an approach from above),
    ``y ~ s c + (c . z) e_z`` is orthogonal to z and projects onto the x-y plane along +c. When that
    vanishes (a horizontal approach along c's normal) y falls back to c projected off z.
    """
    z = np.asarray(z, dtype=np.float64)
    theta3 = np.asarray(theta3, dtype=np.float64)
    c = np.stack([np.cos(theta3), np.sin(theta3), np.zeros_like(theta3)], axis=-1)
    c = np.broadcast_to(c, z.shape)
    cz = np.sum(c * z, axis=-1, keepdims=True)
    s = -z[..., 2:3]
    y = s * c
    y = y + cz * np.array([0.0, 0.0, 1.0])
    n = np.linalg.norm(y, axis=-1, keepdims=True)
    fallback = c - cz * z
    fallback = fallback / np.maximum(np.linalg.norm(fallback, axis=-1, keepdims=True), _EPS)
    return np.where(n > 1e-9, y / np.maximum(n, _EPS), fallback)


def angle_from_closing_axis(y: np.ndarray) -> np.ndarray:
    """theta3 in [-pi, pi) [rad] of (..., 3) closing axes (0 for a vertical axis)."""
    y = np.asarray(y, dtype=np.float64)
    horiz = np.hypot(y[..., 0], y[..., 1])
    t = np.where(horiz > 1e-9, np.arctan2(y[..., 1], y[..., 0]), 0.0)
    return _wrap_pi(t)


def _wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped into [-pi, pi)."""
    return np.mod(np.asarray(a, dtype=np.float64) + math.pi, TWO_PI) - math.pi


def fold_symmetric(theta3: np.ndarray) -> np.ndarray:
    """theta3 [rad] of the equivalent parallel-jaw grasp (turned by pi about z) in [-pi/2, pi/2)."""
    return np.mod(np.asarray(theta3, dtype=np.float64) + math.pi / 2, math.pi) - math.pi / 2


def rotation_from_angles(theta1: np.ndarray, theta2: np.ndarray, theta3: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations R_world_tcp with columns x = y cross z, y (closing), z (approach)."""
    z = approach_from_angles(theta1, theta2)
    y = closing_axis_from_angle(z, theta3)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def angles_from_rotation(R: np.ndarray, symmetric: bool = False) -> np.ndarray:
    """(..., 3) [theta1, theta2, theta3] [rad] of (..., 3, 3) rotations R_world_tcp.

    ``symmetric``: theta3 folded into [-pi/2, pi/2) (the same parallel-jaw grasp).
    """
    R = np.asarray(R, dtype=np.float64)
    theta1, theta2 = angles_from_approach(R[..., :, 2])
    theta3 = angle_from_closing_axis(R[..., :, 1])
    if symmetric:
        theta3 = fold_symmetric(theta3)
    return np.stack([theta1, theta2, theta3], axis=-1)


def pose_from_params(center: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(..., 4, 4) TCP poses T_world_tcp from (..., 3) origins [m] and (..., 3) [theta1, theta2, theta3]."""
    center = np.asarray(center, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    R = rotation_from_angles(angles[..., 0], angles[..., 1], angles[..., 2])
    T = np.zeros(center.shape[:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = center
    T[..., 3, 3] = 1.0
    return T


def params_from_pose(T: np.ndarray, symmetric: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """((..., 3) TCP origins [m], (..., 3) angles [rad]) of (..., 4, 4) poses T_world_tcp."""
    T = np.asarray(T, dtype=np.float64)
    return T[..., :3, 3].copy(), angles_from_rotation(T[..., :3, :3], symmetric=symmetric)


def canonical_suction_yaw(T: np.ndarray, theta3: float = 0.0) -> np.ndarray:
    """Suction poses (free about their approach axis) turned about z so that their theta3 is ``theta3``.

    Use it on suction labels so the network's theta3 head learns one yaw instead of label noise.
    """
    T = np.asarray(T, dtype=np.float64)
    center, ang = params_from_pose(T)
    ang = ang.copy()
    ang[..., 2] = theta3
    return pose_from_params(center, ang)


def rotate_angles_z(angles: np.ndarray, phi: float, symmetric: bool = False) -> np.ndarray:
    """Angles [rad] of poses turned by ``phi`` [rad] about the world vertical (theta1, theta3 shift by phi)."""
    a = np.array(angles, dtype=np.float64, copy=True)
    vertical = np.cos(a[..., 1]) <= 1e-9  # theta1 stays 0 by convention
    a[..., 0] = np.where(vertical, 0.0, np.mod(a[..., 0] + phi, TWO_PI))
    a[..., 2] = fold_symmetric(a[..., 2] + phi) if symmetric else _wrap_pi(a[..., 2] + phi)
    return a
