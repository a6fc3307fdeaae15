"""Losses of the PGS network (the paper, Sec. III).

Prehensile branch, per head (grasp, suction)::

    loss_head = w_focal * focal(positivity) + w_bins * (1 / N_pos) sum_{p in pos} sum_u [CE(bin_u) + MSE(res_u)]
                + w_score * MSE(sigmoid(score), score target) over the positive points

``MSE(res_u)`` compares the residual predicted for the ground-truth bin (PointRCNN's convention; the
other bins' residuals get no gradient). Focal loss as Lin et al.: ``-alpha_t (1 - p_t)^gamma log p_t``
summed and divided by the number of positives (at least 1).

Nonprehensile branch (UOIS)::

    loss_nonpre = lambda_fg * sum_i w_i CE(F_hat_i, F_i) + lambda_co * sum_i w'_i Huber(V'_i - (c_i - D_i))

over the pixels with a depth reading, with ``w_i`` inversely proportional to the pixel count of pixel
i's ground-truth class and ``w'_i``
inversely proportional to the pixel count of its object instance, both normalized to sum to 1 per image.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def sigmoid_focal_loss(logits: torch.Tensor, targets: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0,
                       normalizer: torch.Tensor | float | None = None) -> torch.Tensor:
    """Focal loss of binary ``logits`` against 0/1 ``targets``, summed, divided by ``normalizer``.

    ``normalizer`` defaults to max(1, number of positives), as RetinaNet. ``alpha`` weighs positives
    (``1 - alpha`` negatives); ``gamma = 0`` and ``alpha = 0.5`` give half the binary cross entropy sum.
    """
    t = targets.to(logits.dtype)
    ce = F.binary_cross_entropy_with_logits(logits, t, reduction="none")
    p = torch.sigmoid(logits)
    p_t = p * t + (1 - p) * (1 - t)
    alpha_t = alpha * t + (1 - alpha) * (1 - t)
    loss = alpha_t * (1 - p_t).pow(gamma) * ce
    if normalizer is None:
        normalizer = t.sum().clamp(min=1.0)
    return loss.sum() / normalizer


def bin_residual_loss(bin_logits: list[torch.Tensor], res_pred: list[torch.Tensor], bin_target: torch.Tensor,
                      res_target: torch.Tensor, positive: torch.Tensor) -> torch.Tensor:
    """(1 / N_pos) sum over positive rows and parameters of CE(bins) + MSE(residual at the true bin).

    ``bin_logits[u]``, ``res_pred[u]``: (R, n_u); ``bin_target``: (R, P) int64; ``res_target``: (R, P);
    ``positive``: (R,) bool. Zero (with gradient) when there is no positive row.
    """
    rows = torch.nonzero(positive).squeeze(1)
    if len(rows) == 0:
        return sum(b.sum() * 0.0 for b in bin_logits)
    total = bin_logits[0].new_zeros(())
    for u, (logit, res) in enumerate(zip(bin_logits, res_pred)):
        tb = bin_target[rows, u]
        total = total + F.cross_entropy(logit[rows], tb, reduction="sum")
        r = res[rows].gather(1, tb[:, None]).squeeze(1)
        total = total + F.mse_loss(r, res_target[rows, u].to(r.dtype), reduction="sum")
    return total / len(rows)


def score_loss(score_logits: torch.Tensor, score_target: torch.Tensor, positive: torch.Tensor) -> torch.Tensor:
    """MSE between sigmoid(score logits) and the score targets in [0, 1] over the positive rows."""
    rows = torch.nonzero(positive).squeeze(1)
    if len(rows) == 0:
        return score_logits.sum() * 0.0
    return F.mse_loss(torch.sigmoid(score_logits[rows]), score_target[rows].to(score_logits.dtype))


def head_loss(head: dict, target: dict, prefix: str, w_focal: float, w_bins: float, w_score: float,
              alpha: float, gamma: float) -> dict[str, torch.Tensor]:
    """The three terms of one head; ``target`` has ``positive`` (R,), ``bins`` (R, P), ``res`` (R, P), ``score`` (R,)."""
    pos = target["positive"]
    focal = sigmoid_focal_loss(head["logit"], pos, alpha, gamma)
    bins = bin_residual_loss(head["bins"], head["res"], target["bins"], target["res"], pos)
    score = score_loss(head["score_logit"], target["score"], pos)
    return {f"{prefix}_focal": w_focal * focal, f"{prefix}_bins": w_bins * bins, f"{prefix}_score": w_score * score}


def prehensile_loss(out: dict, targets: dict, loss_cfg) -> dict[str, torch.Tensor]:
    """All prehensile terms and ``total`` = loss_grasp + loss_suction (weights from NetworkLossConfig)."""
    c = loss_cfg
    terms = head_loss(out["grasp"], targets["grasp"], "grasp", c.grasp_focal, c.grasp_bins, c.grasp_score,
                      c.focal_alpha, c.focal_gamma)
    terms.update(head_loss(out["suction"], targets["suction"], "suction", c.suction_focal, c.suction_bins,
                           c.suction_score, c.focal_alpha, c.focal_gamma))
    terms["total"] = sum(terms.values())
    return terms


# ------------------------------------------------------------------------------------------------
# Segmentation
# ------------------------------------------------------------------------------------------------
def inverse_count_weights(labels: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Per-pixel weights (B, H, W) inversely proportional to the count of the pixel's label in its image,
    normalized to sum to 1 per image over ``mask`` (pixels outside get 0; an empty image gets all 0)."""
    B = labels.shape[0]
    flat = labels.reshape(B, -1).long()
    m = torch.ones_like(flat, dtype=torch.bool) if mask is None else mask.reshape(B, -1)
    shift = flat - flat.min()
    n_lab = int(shift.max().item()) + 1 if shift.numel() else 1
    counts = torch.zeros(B, n_lab, device=labels.device)
    counts.scatter_add_(1, shift, m.float())
    w = 1.0 / counts.gather(1, shift).clamp(min=1.0)
    w = w * m.float()
    w = w / w.sum(dim=1, keepdim=True).clamp(min=1e-12)
    return w.view_as(labels).to(torch.float32)


def foreground_loss(logits: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
    """Class-weighted cross entropy, (B, C, H, W) logits vs (B, H, W) class labels, over the ``valid``
    pixels (B, H, W) (pixels without depth or padding carry no label); mean over images."""
    w = inverse_count_weights(labels, valid)
    ce = F.cross_entropy(logits, labels.long(), reduction="none")
    return (w * ce).sum(dim=(1, 2)).mean()


def center_offset_loss(offsets: torch.Tensor, target: torch.Tensor, instance: torch.Tensor,
                       delta_m: float) -> torch.Tensor:
    """Huber loss of predicted offsets (B, 3, H, W) [m] vs the targets c_i - D_i (B, 3, H, W) [m] on object
    pixels (``instance`` (B, H, W) > 0), each instance weighing the same; summed over xyz, mean over images."""
    obj = instance > 0
    w = inverse_count_weights(instance, obj)
    h = F.smooth_l1_loss(offsets, target.to(offsets.dtype), reduction="none", beta=delta_m).sum(dim=1)
    return (w * h).sum(dim=(1, 2)).mean()


def segmentation_loss(out: dict, targets: dict, loss_cfg) -> dict[str, torch.Tensor]:
    """``fg``, ``co`` (weighted) and ``total`` = lambda_fg l_fg + lambda_co l_co."""
    fg = loss_cfg.lambda_fg * foreground_loss(out["fg_logits"], targets["fg_label"], targets.get("valid"))
    co = loss_cfg.lambda_co * center_offset_loss(out["offsets"], targets["center_offset"], targets["instance"],
                                                 loss_cfg.huber_delta_m)
    return {"fg": fg, "co": co, "total": fg + co}
