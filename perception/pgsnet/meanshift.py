"""Mean-shift clustering of predicted object centres into instances (vectorized torch).

Seeds are a farthest point sample of the votes (so small, far clusters get one); every seed climbs to
a density mode with a Gaussian (``exp(-d^2 / (2 h^2))``) or flat (``d <= h``) kernel over all votes;
modes closer than the bandwidth to a denser mode merge into it; every vote joins its nearest mode, and
clusters smaller than ``min_size`` votes are dropped (label 0).
"""

from __future__ import annotations

import numpy as np
import torch

from .pointnet2 import farthest_point_sample


def mean_shift_modes(votes: torch.Tensor, seeds: torch.Tensor, bandwidth: float, kernel: str = "gaussian",
                     max_iters: int = 10, tol: float = 1e-4) -> torch.Tensor:
    """(S, D) modes reached from ``seeds`` (S, D) over ``votes`` (P, D); distances in the votes' unit."""
    x = seeds.clone()
    for _ in range(max_iters):
        d2 = torch.cdist(x, votes).pow(2)
        if kernel == "gaussian":
            w = torch.exp(-d2 / (2.0 * bandwidth ** 2))
        elif kernel == "flat":
            w = (d2 <= bandwidth ** 2).to(votes.dtype)
        else:
            raise ValueError(f"unknown kernel {kernel!r} (valid: gaussian, flat)")
        denom = w.sum(dim=1, keepdim=True)
        new = torch.where(denom > 0, (w @ votes) / denom.clamp(min=1e-12), x)
        shift = (new - x).norm(dim=1).max()
        x = new
        if shift < tol:
            break
    return x


def cluster_centres(votes: np.ndarray | torch.Tensor, bandwidth: float, kernel: str = "gaussian",
                    max_iters: int = 10, num_seeds: int = 100, min_size: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(labels (P,) int64: 1..K per cluster, 0 dropped; modes (K, D)) of votes (P, D) (e.g. centres [m])."""
    v = torch.as_tensor(votes, dtype=torch.float32)
    P = len(v)
    if P == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, v.shape[1] if v.ndim == 2 else 3), dtype=np.float32)
    seed_idx = farthest_point_sample(v.numpy(), min(num_seeds, P), "vanilla", start_idx=0) if P > num_seeds \
        else np.arange(P)
    modes = mean_shift_modes(v, v[torch.from_numpy(seed_idx)], bandwidth, kernel, max_iters)
    # density of each mode: kernel mass within the bandwidth
    density = (torch.cdist(modes, v) <= bandwidth).sum(dim=1)
    order = torch.argsort(density, descending=True)
    kept: list[int] = []
    for i in order.tolist():
        if all(float((modes[i] - modes[j]).norm()) > bandwidth for j in kept):
            kept.append(i)
    centres = modes[kept]
    assign = torch.cdist(v, centres).argmin(dim=1)
    counts = torch.bincount(assign, minlength=len(kept))
    good = torch.nonzero(counts >= max(min_size, 1)).squeeze(1)
    # relabel surviving clusters 1..K by decreasing size
    good = good[torch.argsort(counts[good], descending=True)]
    lut = torch.zeros(len(kept), dtype=torch.int64)
    lut[good] = torch.arange(1, len(good) + 1)
    labels = lut[assign]
    return labels.numpy(), centres[good].numpy()
