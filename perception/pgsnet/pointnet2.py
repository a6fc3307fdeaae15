"""PointNet++ with multi-scale grouping (Qi et al. 2017), split into a geometry step and a learned step.

The geometry (farthest point sampling with ``fpsample``, ball queries and the 3-NN interpolation
weights with scipy's cKDTree) does not depend on the weights, so :func:`build_plan` computes it once
per cloud in numpy (in DataLoader workers during training); :class:`PointNet2MSG` then runs only
gathers and shared MLPs in torch, on the CPU or a GPU.

Ball query: the at most K nearest neighbours within the radius (PointNet++ takes the first K found in
index order, an arbitrary subset of the ball); empty slots repeat the nearest neighbour (the centroid
itself). Shared MLPs work channels-last on (rows, channels) matrices. The first layer of each scale is
applied to the source points before grouping: ``W [(x_j - x_i) / r; f_j] = (W_x x_j / r + W_f f_j) -
W_x x_i / r``, identical to grouping first and much cheaper when a level has fewer points than groups.
"""

from __future__ import annotations

from dataclasses import dataclass

import fpsample
import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import nn


# ------------------------------------------------------------------------------------------------
# Geometry (numpy)
# ------------------------------------------------------------------------------------------------
def farthest_point_sample(points: np.ndarray, n_samples: int, method: str = "bucket_kdline",
                          kdline_height: int = 7, start_idx: int = 0) -> np.ndarray:
    """(n_samples,) int64 indices of a farthest point sampling of ``points`` (N, 3) [m], from ``start_idx``."""
    n = len(points)
    if n_samples >= n:
        return np.arange(n, dtype=np.int64)
    pc = np.ascontiguousarray(points, dtype=np.float32)
    if method == "bucket_kdline":
        h = int(min(kdline_height, max(1, int(np.log2(n)) - 1)))
        idx = fpsample.bucket_fps_kdline_sampling(pc, n_samples, h, start_idx=start_idx)
    elif method == "bucket_kdtree":
        idx = fpsample.bucket_fps_kdtree_sampling(pc, n_samples, start_idx=start_idx)
    elif method == "npdu_kdtree":
        idx = fpsample.fps_npdu_kdtree_sampling(pc, n_samples, start_idx=start_idx)
    elif method == "vanilla":
        idx = fpsample.fps_sampling(pc, n_samples, start_idx=start_idx)
    else:
        raise ValueError(f"unknown FPS method {method!r} (valid: bucket_kdline, bucket_kdtree, npdu_kdtree, vanilla)")
    return np.asarray(idx, dtype=np.int64)


def ball_query(tree: cKDTree, n_source: int, centroids: np.ndarray, radii: tuple[float, ...],
               nsamples: tuple[int, ...]) -> list[np.ndarray]:
    """Per scale, (M, K_s) int64 indices of the at most K_s nearest source points within radius r_s [m].

    Slots without a neighbour in the ball repeat the nearest one. One KD-tree query serves all scales.
    """
    k = max(nsamples)
    dist, idx = tree.query(centroids, k=k, distance_upper_bound=max(radii), workers=1)
    dist = dist.reshape(len(centroids), k)
    idx = idx.reshape(len(centroids), k)
    out = []
    for r, ks in zip(radii, nsamples):
        d, i = dist[:, :ks], idx[:, :ks].copy()
        missing = (d > r) | (i >= n_source)
        i[missing] = np.broadcast_to(i[:, :1], i.shape)[missing]
        out.append(i.astype(np.int64))
    return out


def three_nn(tree: cKDTree, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(idx (T, 3) int64, weights (T, 3) float32) inverse-distance 3-NN interpolation from the tree's points."""
    k = min(3, tree.n)
    dist, idx = tree.query(targets, k=k, workers=1)
    dist, idx = dist.reshape(len(targets), k), idx.reshape(len(targets), k)
    if k < 3:  # fewer than 3 coarse points: pad by repeating
        idx = np.concatenate([idx, np.repeat(idx[:, :1], 3 - k, axis=1)], axis=1)
        dist = np.concatenate([dist, np.repeat(dist[:, :1], 3 - k, axis=1)], axis=1)
    w = 1.0 / (dist + 1e-8)
    w = w / w.sum(axis=1, keepdims=True)
    return idx.astype(np.int64), w.astype(np.float32)


@dataclass(frozen=True)
class SamplingPlan:
    """The weight-independent geometry of one cloud through the PointNet++ levels.

    ``xyz[0]`` is the input cloud (N, 3) [m]; ``xyz[l + 1] = xyz[l][sample_idx[l]]``;
    ``group_idx[l][s]`` (M_{l+1}, K_s) indexes ``xyz[l]``; ``interp_idx[l]`` / ``interp_w[l]``
    (N_l, 3) interpolate level l + 1 features onto level l points.
    """

    xyz: tuple[np.ndarray, ...]
    sample_idx: tuple[np.ndarray, ...]
    group_idx: tuple[tuple[np.ndarray, ...], ...]
    interp_idx: tuple[np.ndarray, ...]
    interp_w: tuple[np.ndarray, ...]


def build_plan(points: np.ndarray, net_cfg, start_idx: int = 0) -> SamplingPlan:
    """Sample, group and interpolation weights of a cloud (N, 3) [m] for ``net_cfg`` (PrehensileNetConfig)."""
    xyz = [np.ascontiguousarray(points, dtype=np.float32)]
    sample_idx, group_idx, trees = [], [], []
    for level, m in enumerate(net_cfg.sa_npoints):
        src = xyz[-1]
        tree = cKDTree(src)
        trees.append(tree)
        sidx = farthest_point_sample(src, m, net_cfg.fps, net_cfg.fps_kdline_height,
                                     start_idx=start_idx if level == 0 else 0)
        ctr = src[sidx]
        group_idx.append(tuple(ball_query(tree, len(src), ctr, net_cfg.sa_radii_m[level], net_cfg.sa_nsamples[level])))
        sample_idx.append(sidx)
        xyz.append(ctr)
    interp_idx, interp_w = [], []
    for level in range(len(net_cfg.sa_npoints)):
        i, w = three_nn(cKDTree(xyz[level + 1]), xyz[level])
        interp_idx.append(i)
        interp_w.append(w)
    return SamplingPlan(tuple(xyz), tuple(sample_idx), tuple(group_idx), tuple(interp_idx), tuple(interp_w))


@dataclass
class BatchedPlan:
    """Plans of B clouds of equal size stacked, indices offset into flattened (B * N_l) rows, as tensors."""

    xyz: list[torch.Tensor]  # (B * N_l, 3)
    sample_idx: list[torch.Tensor]  # (B * N_{l+1},)
    group_idx: list[list[torch.Tensor]]  # (B * N_{l+1}, K_s)
    interp_idx: list[torch.Tensor]  # (B * N_l, 3)
    interp_w: list[torch.Tensor]  # (B * N_l, 3)
    batch_size: int

    def to(self, device) -> "BatchedPlan":
        return BatchedPlan(
            [t.to(device) for t in self.xyz], [t.to(device) for t in self.sample_idx],
            [[t.to(device) for t in g] for g in self.group_idx], [t.to(device) for t in self.interp_idx],
            [t.to(device) for t in self.interp_w], self.batch_size)


def collate_plans(plans: list[SamplingPlan]) -> BatchedPlan:
    """Stack plans of clouds with the same point count (offsets make every index global)."""
    L = len(plans[0].sample_idx)
    sizes = [len(x) for x in plans[0].xyz]
    for p in plans:
        if [len(x) for x in p.xyz] != sizes:
            raise ValueError(f"plans differ in level sizes: {[len(x) for x in p.xyz]} vs {sizes}")
    xyz = [torch.from_numpy(np.concatenate([p.xyz[l] for p in plans])) for l in range(L + 1)]
    sample_idx, group_idx, interp_idx, interp_w = [], [], [], []
    for l in range(L):
        off_src = [b * sizes[l] for b in range(len(plans))]
        off_dst = [b * sizes[l + 1] for b in range(len(plans))]
        sample_idx.append(torch.from_numpy(np.concatenate([p.sample_idx[l] + o for p, o in zip(plans, off_src)])))
        group_idx.append([torch.from_numpy(np.concatenate([p.group_idx[l][s] + o for p, o in zip(plans, off_src)]))
                          for s in range(len(plans[0].group_idx[l]))])
        interp_idx.append(torch.from_numpy(np.concatenate([p.interp_idx[l] + o for p, o in zip(plans, off_dst)])))
        interp_w.append(torch.from_numpy(np.concatenate([p.interp_w[l] for p in plans])))
    return BatchedPlan(xyz, sample_idx, group_idx, interp_idx, interp_w, len(plans))


# ------------------------------------------------------------------------------------------------
# Learned layers (torch)
# ------------------------------------------------------------------------------------------------
def shared_mlp(channels: list[int]) -> nn.Sequential:
    """Linear + BatchNorm + ReLU per width, on (rows, channels) inputs."""
    layers: list[nn.Module] = []
    for a, b in zip(channels[:-1], channels[1:]):
        layers += [nn.Linear(a, b, bias=False), nn.BatchNorm1d(b), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class GroupScale(nn.Module):
    """One scale of an MSG set abstraction: group within radius r, shared MLP, max-pool over the group."""

    def __init__(self, in_features: int, radius: float, widths: tuple[int, ...]):
        super().__init__()
        self.radius = float(radius)
        self.first = nn.Linear(3 + in_features, widths[0], bias=False)
        self.first_bn = nn.BatchNorm1d(widths[0])
        self.rest = shared_mlp(list(widths))
        self.out_channels = widths[-1]

    def forward(self, xyz_src: torch.Tensor, feat_src: torch.Tensor | None, xyz_ctr: torch.Tensor,
                group: torch.Tensor) -> torch.Tensor:
        w_x = self.first.weight[:, :3]
        a = (xyz_src / self.radius) @ w_x.t()
        if feat_src is not None:
            a = a + feat_src @ self.first.weight[:, 3:].t()
        b = (xyz_ctr / self.radius) @ w_x.t()
        m, k = group.shape
        h = (a[group.reshape(-1)].view(m, k, -1) - b[:, None, :]).reshape(m * k, -1)
        h = torch.relu(self.first_bn(h))
        h = self.rest(h)
        return h.view(m, k, -1).amax(dim=1)


class SetAbstractionMSG(nn.Module):
    """Multi-scale grouping set abstraction: the scales' pooled features concatenated."""

    def __init__(self, in_features: int, radii: tuple[float, ...], mlps: tuple[tuple[int, ...], ...]):
        super().__init__()
        self.scales = nn.ModuleList(GroupScale(in_features, r, m) for r, m in zip(radii, mlps))
        self.out_channels = sum(s.out_channels for s in self.scales)

    def forward(self, xyz_src, feat_src, xyz_ctr, groups):
        return torch.cat([s(xyz_src, feat_src, xyz_ctr, g) for s, g in zip(self.scales, groups)], dim=1)


class FeaturePropagation(nn.Module):
    """3-NN inverse-distance interpolation of coarse features, concatenated with the skip features, MLP."""

    def __init__(self, in_channels: int, widths: tuple[int, ...]):
        super().__init__()
        self.mlp = shared_mlp([in_channels, *widths])
        self.out_channels = widths[-1]

    def forward(self, feat_coarse, feat_skip, idx, w):
        interp = (feat_coarse[idx.reshape(-1)].view(idx.shape[0], 3, -1) * w[..., None]).sum(dim=1)
        h = interp if feat_skip is None else torch.cat([interp, feat_skip], dim=1)
        return self.mlp(h)


class PointNet2MSG(nn.Module):
    """PointNet++ MSG backbone: per-point features (B * N, C) of a batched plan."""

    def __init__(self, net_cfg):
        super().__init__()
        self.height_scale_m = float(net_cfg.height_scale_m)
        in_feat = 1  # the point height
        self.sa = nn.ModuleList()
        skip_channels = [in_feat]
        for level in range(len(net_cfg.sa_npoints)):
            sa = SetAbstractionMSG(in_feat, net_cfg.sa_radii_m[level], net_cfg.sa_mlps[level])
            self.sa.append(sa)
            in_feat = sa.out_channels
            skip_channels.append(in_feat)
        self.fp = nn.ModuleList()
        coarse = skip_channels[-1]
        fps = [None] * len(net_cfg.sa_npoints)
        for level in reversed(range(len(net_cfg.sa_npoints))):
            fp = FeaturePropagation(coarse + skip_channels[level], net_cfg.fp_mlps[level])
            fps[level] = fp
            coarse = fp.out_channels
        self.fp = nn.ModuleList(fps)
        self.out_channels = self.fp[0].out_channels

    def forward(self, plan: BatchedPlan) -> torch.Tensor:
        feats = [plan.xyz[0][:, 2:3] / self.height_scale_m]
        for level, sa in enumerate(self.sa):
            feats.append(sa(plan.xyz[level], feats[level], plan.xyz[level + 1], plan.group_idx[level]))
        h = feats[-1]
        for level in reversed(range(len(self.sa))):
            h = self.fp[level](h, feats[level], plan.interp_idx[level], plan.interp_w[level])
        return h
