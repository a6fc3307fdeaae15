"""A PhoXi-like depth noise model (``world.camera.noise``; ``enabled: false`` for ideal depth).

What a structured-light industrial sensor does to depth, in this order:

1. *edge dropouts*: a pixel next to a depth step larger than ``edge_threshold`` [m] (to any of its
   4 neighbours, or beside an invalid pixel) is lost with probability ``edge_dropout`` (the pattern
   is smeared across the step, the sensor reports nothing);
2. *depth noise*: Gaussian with standard deviation ``depth_std`` [m] along the optical axis;
3. *quantization*: depth rounded to multiples of ``quantization`` [m] (0: off).

Invalid pixels stay invalid; every random number comes from the generator passed in.
"""

from __future__ import annotations

import numpy as np

from executive.config import NoiseConfig


def depth_edges(depth: np.ndarray, valid: np.ndarray, threshold: float) -> np.ndarray:
    """(H, W) bool: valid pixels whose depth differs by more than ``threshold`` [m] from a 4-neighbour,
    or that touch an invalid pixel."""
    d = np.where(valid, depth, np.inf)
    edge = np.zeros(depth.shape, bool)
    for axis in (0, 1):
        a = np.swapaxes(d, 0, axis)
        e = np.swapaxes(edge, 0, axis)
        with np.errstate(invalid="ignore"):
            step = np.abs(a[1:] - a[:-1])
        big = ~(step <= threshold)  # inf and nan count as steps
        e[1:] |= big
        e[:-1] |= big
    return edge & valid


def apply_noise(depth: np.ndarray, valid: np.ndarray, cfg: NoiseConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Noisy ``(depth, valid)`` (float32 [m], bool) from ideal ones; invalid depth is set to 0."""
    depth = np.asarray(depth, np.float64)
    valid = np.asarray(valid, bool).copy()
    if cfg.edge_dropout > 0.0:
        edges = depth_edges(depth, valid, cfg.edge_threshold)
        valid &= ~(edges & (rng.random(depth.shape) < cfg.edge_dropout))
    noisy = depth + (rng.normal(0.0, cfg.depth_std, depth.shape) if cfg.depth_std > 0.0 else 0.0)
    if cfg.quantization > 0.0:
        noisy = np.round(noisy / cfg.quantization) * cfg.quantization
    noisy = np.where(valid, noisy, 0.0)
    return noisy.astype(np.float32), valid
