"""The prehensile branch: one PointNet++ MSG backbone, a grasp head and a suction head (the paper, III-A/B).

Per point, the grasp head predicts a positivity logit, a score logit and, for each of x, y, z, width,
theta1, theta2, theta3, ``n`` bin logits and ``n`` residuals (one per bin); the suction head the same
for theta1..3 (the suction centre is the point itself). :func:`decode_grasps` / :func:`decode_suctions`
turn the outputs into TCP poses in the world frame with the conventions of :mod:`.bins`, ranked by
the confidence positivity x predicted quality (focal-loss probabilities are not calibrated: like
RetinaNet, candidates need only a low positivity, 0.05 by default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from .bins import PrehensileCoding, decode_params, pose_from_params
from .pointnet2 import BatchedPlan, PointNet2MSG


@dataclass(frozen=True)
class HeadLayout:
    """Column layout of a head's output: [positivity, score, (bins_p, residuals_p) for each parameter p]."""

    num_bins: tuple[int, ...]

    @property
    def width(self) -> int:
        return 2 + 2 * sum(self.num_bins)

    def split(self, out: torch.Tensor) -> dict:
        """``{"logit": (R,), "score_logit": (R,), "bins": [(R, n_p)], "res": [(R, n_p)]}`` views of (R, width)."""
        bins, res = [], []
        c = 2
        for n in self.num_bins:
            bins.append(out[:, c:c + n])
            res.append(out[:, c + n:c + 2 * n])
            c += 2 * n
        return {"logit": out[:, 0], "score_logit": out[:, 1], "bins": bins, "res": res}


class Head(nn.Module):
    """Per-point MLP: Linear + BN + ReLU, then a linear output of the layout's width."""

    def __init__(self, in_channels: int, hidden: int, layout: HeadLayout):
        super().__init__()
        self.layout = layout
        self.net = nn.Sequential(nn.Linear(in_channels, hidden, bias=False), nn.BatchNorm1d(hidden),
                                 nn.ReLU(inplace=True), nn.Linear(hidden, layout.width))
        with torch.no_grad():  # focal-loss prior (Lin et al.): start with p(positive) ~ 0.01
            self.net[-1].bias[0] = -float(np.log(99.0))

    def forward(self, feats: torch.Tensor) -> dict:
        return self.layout.split(self.net(feats))


class PrehensileNet(nn.Module):
    """PointNet++ MSG backbone with the grasp head and the suction head on the shared point features."""

    def __init__(self, net_cfg, coding: PrehensileCoding):
        super().__init__()
        self.backbone = PointNet2MSG(net_cfg)
        c = self.backbone.out_channels
        self.grasp_layout = HeadLayout(coding.grasp_bins())
        self.suction_layout = HeadLayout(coding.suction_bins())
        self.grasp_head = Head(c, net_cfg.head_channels, self.grasp_layout)
        self.suction_head = Head(c, net_cfg.head_channels, self.suction_layout)

    def forward(self, plan: BatchedPlan) -> dict:
        """``{"grasp": head dict, "suction": head dict}``, rows = the B * N input points in plan order."""
        feats = self.backbone(plan)
        return {"grasp": self.grasp_head(feats), "suction": self.suction_head(feats)}


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


# ------------------------------------------------------------------------------------------------
# Decoding
# ------------------------------------------------------------------------------------------------
def _argmax_decode(coders, head: dict, rows: torch.Tensor) -> np.ndarray:
    bins = np.stack([b[rows].argmax(dim=1).cpu().numpy() for b in head["bins"]], axis=1)
    res = np.stack([r[rows].gather(1, torch.from_numpy(bins[:, i:i + 1]).to(r.device)).squeeze(1).cpu().numpy()
                    for i, r in enumerate(head["res"])], axis=1)
    return decode_params(coders, bins, res)


@dataclass(frozen=True)
class GraspPredictions:
    """Decoded grasps: TCP poses T_world_tcp (G, 4, 4), opening widths (G,) [m], scores (G,) in [0, 1]
    (the confidence positivity x predicted quality, what proposals are ranked by), the positivity
    probabilities and predicted qualities (G,), and the index of the cloud point that proposed each (G,)."""

    poses: np.ndarray
    widths: np.ndarray
    scores: np.ndarray
    probs: np.ndarray
    quality: np.ndarray
    point_idx: np.ndarray


@dataclass(frozen=True)
class SuctionPredictions:
    """Decoded suctions: TCP poses T_world_tcp (S, 4, 4) at the cup-face centre, scores (positivity x
    quality), positivity probabilities, predicted qualities, point indices."""

    poses: np.ndarray
    scores: np.ndarray
    probs: np.ndarray
    quality: np.ndarray
    point_idx: np.ndarray


def _select(head: dict, threshold: float, max_rows: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rows with positivity >= threshold, the best ``max_rows`` by confidence = positivity x quality."""
    prob = torch.sigmoid(head["logit"])
    quality = torch.sigmoid(head["score_logit"])
    rows = torch.nonzero(prob >= threshold).squeeze(1)
    if len(rows) > max_rows:  # keep the most confident candidates before decoding (NMS thins them later)
        rows = rows[torch.topk((prob * quality)[rows], max_rows).indices]
    return rows, prob[rows], quality[rows]


def decode_grasps(out: dict, points: np.ndarray, coding: PrehensileCoding, threshold: float,
                  max_candidates: int = 4096) -> GraspPredictions:
    """Grasps of one cloud (N points, network rows in cloud order) with positivity >= ``threshold``."""
    head = out["grasp"]
    rows, prob, quality = _select(head, threshold, max_candidates)
    idx = rows.cpu().numpy()
    vals = _argmax_decode(coding.grasp, head, rows) if len(idx) else np.zeros((0, 7))
    centers = np.asarray(points, dtype=np.float64)[idx] + vals[:, 0:3]
    poses = pose_from_params(centers, vals[:, 4:7])
    p, q = prob.cpu().numpy().astype(np.float64), quality.cpu().numpy().astype(np.float64)
    return GraspPredictions(poses, vals[:, 3].copy(), p * q, p, q, idx)


def decode_suctions(out: dict, points: np.ndarray, coding: PrehensileCoding, threshold: float,
                    max_candidates: int = 4096) -> SuctionPredictions:
    """Suctions of one cloud at the proposing points, positivity >= ``threshold``."""
    head = out["suction"]
    rows, prob, quality = _select(head, threshold, max_candidates)
    idx = rows.cpu().numpy()
    vals = _argmax_decode(coding.suction, head, rows) if len(idx) else np.zeros((0, 3))
    poses = pose_from_params(np.asarray(points, dtype=np.float64)[idx], vals)
    p, q = prob.cpu().numpy().astype(np.float64), quality.cpu().numpy().astype(np.float64)
    return SuctionPredictions(poses, p * q, p, q, idx)


def pose_nms(poses: np.ndarray, scores: np.ndarray, distance_m: float, angle_rad: float,
             max_keep: int, symmetric_y: bool = False) -> np.ndarray:
    """Indices (best first) kept by greedy non-maximum suppression of TCP poses (GraspNet's grasp NMS).

    A pose is suppressed when a better-scored kept pose has its origin within ``distance_m`` [m] and a
    rotation within ``angle_rad`` [rad] of it (``symmetric_y``: a parallel-jaw grasp also matches its
    turn by pi about z).
    """
    order = np.argsort(-np.asarray(scores), kind="stable")
    if len(order) == 0:
        return order
    P = poses[order, :3, 3]
    R = poses[order, :3, :3]
    keep: list[int] = []
    suppressed = np.zeros(len(order), dtype=bool)
    cos_thr = np.cos(angle_rad)
    for i in range(len(order)):
        if suppressed[i]:
            continue
        keep.append(i)
        if len(keep) >= max_keep:
            break
        near = np.linalg.norm(P - P[i], axis=1) <= distance_m
        # rotation angle of R_i^T R_j: trace = 1 + 2 cos(angle)
        tr = np.einsum("kj,nkj->n", R[i], R)
        close = (tr - 1.0) / 2.0 >= cos_thr
        if symmetric_y:
            flip = np.diag([-1.0, -1.0, 1.0])
            tr_f = np.einsum("kj,nkj->n", R[i] @ flip, R)
            close |= (tr_f - 1.0) / 2.0 >= cos_thr
        suppressed |= near & close
    return order[np.asarray(keep, dtype=np.int64)]
