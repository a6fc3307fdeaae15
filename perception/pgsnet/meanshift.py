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
                     max_iters: int = 10, tol: float | None = None) -> torch.Tensor:
    """(S, D) modes reached from ``seeds`` (S, D) over ``votes`` (P, D); distances in the votes' unit.

    A seed stops moving once its step is below ``tol`` (default: 1 % of the bandwidth).
    """
    if kernel not in ("gaussian", "flat"):
        raise ValueError(f"unknown kernel {kernel!r} (valid: gaussian, flat)")
    tol = 0.01 * bandwidth if tol is None else tol
    x = seeds.clone()
    active = torch.arange(len(x))
    for _ in range(max_iters):
        if len(active) == 0:
            break
        xa = x[active]
        d2 = torch.cdist(xa, votes).pow_(2)
        if kernel == "gaussian":
            w = d2.mul_(-0.5 / bandwidth ** 2).exp_()
        else:
            w = (d2 <= bandwidth ** 2).to(votes.dtype)
        denom = w.sum(dim=1, keepdim=True)
        new = torch.where(denom > 0, (w @ votes) / denom.clamp(min=1e-12), xa)
        moved = (new - xa).norm(dim=1) >= tol
        x[active] = new
        active = active[moved]
    return x


def cluster_centres(votes: np.ndarray | torch.Tensor, bandwidth: float, kernel: str = "gaussian",
                    max_iters: int = 10, num_seeds: int = 100, min_size: int = 0,
                    max_votes: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """(labels (P,) int64: 1..K per cluster, 0 dropped; modes (K, D)) of votes (P, D) (e.g. centres [m]).

    The modes are climbed over at most ``max_votes`` votes (an even subsample of larger sets); every
    vote is then assigned to its nearest mode.
    """
    v = torch.as_tensor(np.asarray(votes), dtype=torch.float32)
    P = len(v)
    if P == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, v.shape[1] if v.ndim == 2 else 3), dtype=np.float32)
    support = v[::-(-P // max_votes)] if P > max_votes else v
    seed_idx = farthest_point_sample(support.numpy(), min(num_seeds, len(support)), "vanilla", start_idx=0)
    modes = mean_shift_modes(support, support[torch.from_numpy(seed_idx)], bandwidth, kernel, max_iters)
    # merge: the densest mode first, then every mode farther than the bandwidth from all kept ones
    density = (torch.cdist(modes, support) <= bandwidth).sum(dim=1).numpy()
    dmm = torch.cdist(modes, modes).numpy()
    kept: list[int] = []
    for i in np.argsort(-density, kind="stable"):
        if not kept or dmm[i, kept].min() > bandwidth:
            kept.append(int(i))
    centres = modes[kept]
    assign = torch.cdist(v, centres).argmin(dim=1)
    counts = torch.bincount(assign, minlength=len(kept))
    good = torch.nonzero(counts >= max(min_size, 1)).squeeze(1)
    # relabel surviving clusters 1..K by decreasing size
    good = good[torch.argsort(counts[good], descending=True, stable=True)]
    lut = torch.zeros(len(kept), dtype=torch.int64)
    lut[good] = torch.arange(1, len(good) + 1)
    labels = lut[assign]
    return labels.numpy(), centres[good].numpy()
