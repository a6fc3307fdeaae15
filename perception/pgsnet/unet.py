"""The nonprehensile branch's improved U-Net (the paper, Sec. III-C; UOIS's depth-seeding network).

Input: the organized world XYZ image (the back-projected depth, 3 channels). Every 3x3 convolution is
followed by GroupNorm and ReLU; the bottleneck's first convolution is dilated; the 6th, 8th and 10th
convolutions (the second of encoder levels 3 and 4 and of the bottleneck) are ESP modules (Mehta et al.,
ESPNet: a 1x1 reduction, K parallel 3x3 convolutions with dilations 1, 2, 4, ..., hierarchical feature
fusion — each branch's output added to the next before concatenation — and a residual connection).
Outputs: foreground logits (num_classes) and 3-D offsets [m] from each pixel's point to its object's
centre, at the input resolution.

Convolution count: encoder 1-2 (level 1), 3-4 (level 2), 5-6 (level 3), 7-8 (level 4), bottleneck
9-10, then the decoder's two convolutions per level.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


def conv_gn_relu(cin: int, cout: int, groups: int, dilation: int = 1) -> nn.Sequential:
    """3x3 convolution (padding keeps the size) + GroupNorm + ReLU."""
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=dilation, dilation=dilation, bias=False),
                         nn.GroupNorm(groups, cout), nn.ReLU(inplace=True))


class ESPModule(nn.Module):
    """Efficient spatial pyramid: reduce (1x1), split into K dilated 3x3 branches, fuse hierarchically, concat.

    ``cout = K * d``; the branch dilations are 1, 2, 4, ..., 2^(K-1); a residual connection adds the
    input when ``cin == cout``; GroupNorm + ReLU after the concatenation.
    """

    def __init__(self, cin: int, cout: int, branches: int, groups: int):
        super().__init__()
        if cout % branches:
            raise ValueError(f"ESP output channels {cout} must split into {branches} branches")
        d = cout // branches
        self.reduce = nn.Conv2d(cin, d, 1, bias=False)
        self.branches = nn.ModuleList(nn.Conv2d(d, d, 3, padding=2 ** k, dilation=2 ** k, bias=False)
                                      for k in range(branches))
        self.norm = nn.GroupNorm(groups, cout)
        self.residual = cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        r = self.reduce(x)
        outs = []
        acc = None
        for b in self.branches:
            y = b(r)
            acc = y if acc is None else acc + y  # hierarchical feature fusion
            outs.append(acc)
        y = torch.cat(outs, dim=1)
        if self.residual:
            y = y + x
        return F.relu(self.norm(y), inplace=True)


class SegmentationUNet(nn.Module):
    """The improved U-Net: XYZ image (B, 3, H, W), H and W multiples of 16 -> fg logits, offsets [m]."""

    def __init__(self, seg_cfg):
        super().__init__()
        c1, c2, c3, c4, c5 = seg_cfg.channels
        g, k = seg_cfg.groups, seg_cfg.esp_branches
        self.xyz_scale_m = float(seg_cfg.xyz_scale_m)
        self.num_classes = seg_cfg.num_classes
        self.enc1 = nn.Sequential(conv_gn_relu(3, c1, g), conv_gn_relu(c1, c1, g))  # conv 1, 2
        self.enc2 = nn.Sequential(conv_gn_relu(c1, c2, g), conv_gn_relu(c2, c2, g))  # conv 3, 4
        self.enc3 = nn.Sequential(conv_gn_relu(c2, c3, g), ESPModule(c3, c3, k, g))  # conv 5, ESP 6
        self.enc4 = nn.Sequential(conv_gn_relu(c3, c4, g), ESPModule(c4, c4, k, g))  # conv 7, ESP 8
        self.bottleneck = nn.Sequential(conv_gn_relu(c4, c5, g, dilation=seg_cfg.bottleneck_dilation),
                                        ESPModule(c5, c5, k, g))  # conv 9 (dilated), ESP 10
        self.dec4 = nn.Sequential(conv_gn_relu(c5 + c4, c4, g), conv_gn_relu(c4, c4, g))
        self.dec3 = nn.Sequential(conv_gn_relu(c4 + c3, c3, g), conv_gn_relu(c3, c3, g))
        self.dec2 = nn.Sequential(conv_gn_relu(c3 + c2, c2, g), conv_gn_relu(c2, c2, g))
        self.dec1 = nn.Sequential(conv_gn_relu(c2 + c1, c1, g), conv_gn_relu(c1, c1, g))
        self.fg_head = nn.Conv2d(c1, self.num_classes, 1)
        self.offset_head = nn.Conv2d(c1, 3, 1)
        with torch.no_grad():  # start from zero offsets (every pixel votes for itself), not random metres
            self.offset_head.weight.mul_(0.01)
            self.offset_head.bias.zero_()

    @staticmethod
    def _up(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)

    def forward(self, x: torch.Tensor) -> dict:
        """``x``: normalized XYZ (see :func:`prepare_xyz`). ``{"fg_logits": (B, C, H, W), "offsets": (B, 3, H, W) [m]}``."""
        e1 = self.enc1(x)
        e2 = self.enc2(F.max_pool2d(e1, 2))
        e3 = self.enc3(F.max_pool2d(e2, 2))
        e4 = self.enc4(F.max_pool2d(e3, 2))
        b = self.bottleneck(F.max_pool2d(e4, 2))
        d4 = self.dec4(torch.cat([self._up(b, e4), e4], dim=1))
        d3 = self.dec3(torch.cat([self._up(d4, e3), e3], dim=1))
        d2 = self.dec2(torch.cat([self._up(d3, e2), e2], dim=1))
        d1 = self.dec1(torch.cat([self._up(d2, e1), e1], dim=1))
        return {"fg_logits": self.fg_head(d1), "offsets": self.offset_head(d1) * self.xyz_scale_m}


# ------------------------------------------------------------------------------------------------
# Input preparation
# ------------------------------------------------------------------------------------------------
def subsample(image: np.ndarray, stride: int) -> np.ndarray:
    """Every ``stride``-th pixel (rows and columns) of an (H, W, ...) image (no blur across depth edges)."""
    return image[::stride, ::stride]


def padded_size(h: int, w: int, multiple: int = 16) -> tuple[int, int]:
    return (-(-h // multiple) * multiple, -(-w // multiple) * multiple)


def prepare_xyz(xyz_world: np.ndarray, seg_cfg, valid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Network input (3, Hp, Wp) float32 of a world XYZ image (H, W, 3) [m], at the network's resolution.

    Returns (input, valid mask (h, w) at the subsampled resolution, xy centre [m] subtracted). Invalid
    pixels (NaN, all-zero, or ``valid`` False) are 0 in the input; x and y are centred on the mean of
    the valid pixels; everything is divided by ``xyz_scale_m``; zero padding at the bottom/right to a
    multiple of 16.
    """
    s = seg_cfg.input_stride
    xyz = np.asarray(subsample(xyz_world, s), dtype=np.float32)
    ok = np.isfinite(xyz).all(axis=-1) & (np.abs(xyz).sum(axis=-1) > 0)
    if valid is not None:
        ok &= np.asarray(subsample(valid, s), dtype=bool)
    xyz = np.where(ok[..., None], xyz, 0.0).astype(np.float32)
    center = np.zeros(3, dtype=np.float32)
    if ok.any():
        center[:2] = xyz[ok][:, :2].mean(axis=0)
    x = np.where(ok[..., None], (xyz - center) / seg_cfg.xyz_scale_m, 0.0).astype(np.float32)
    h, w = ok.shape
    hp, wp = padded_size(h, w)
    out = np.zeros((3, hp, wp), dtype=np.float32)
    out[:, :h, :w] = x.transpose(2, 0, 1)
    return out, ok, center
