"""The on-disk training sample (one ``.npz`` per scene) and the torch datasets that read it.

Sample format, version 1 (``numpy.savez_compressed``; world frame, metres, radians; N cloud points,
H x W image pixels)::

    format_version    ()        int     1
    points            (N, 3)    float32 cloud points in world [m]
    grasp_positive    (N,)      bool    the point proposes a good grasp
    grasp_center      (N, 3)    float32 that grasp's TCP origin (midway between the fingertips) [m]
    grasp_angles      (N, 3)    float32 its theta1 (azimuth), theta2 (elevation), theta3 (in-plane) [rad]
    grasp_width       (N,)      float32 its opening width [m]
    grasp_score       (N,)      float32 its quality in [0, 1]
    suction_positive  (N,)      bool    the point is a good suction point (the TCP is the point itself)
    suction_angles    (N, 3)    float32 theta1..3 of the suction approach (inward normal) [rad]
    suction_score     (N,)      float32 seal quality in [0, 1]
    xyz_image         (H, W, 3) float32 organized world XYZ [m], 0 where invalid
    valid             (H, W)    bool    pixels with a depth reading
    fg_label          (H, W)    uint8   0 background, 1 table, 2 object
    instance          (H, W)    int32   0 not an object, 1..K object instances
    center_offset     (H, W, 3) float32 object centre minus the pixel's point [m] (0 off objects)
    cloud_pixel       (N, 2)    int32   optional: row, col of each point in the image

Targets of non-positive points are ignored (any finite value). The angle conventions are
:mod:`perception.pgsnet.bins`'. :func:`sample_from_labels` builds a sample from pose-level labels
(TCP poses 4 x 4, the sensor's ``seg`` image and the object centres), as the dataset builder has them.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from .bins import PrehensileCoding, encode_params, params_from_pose, rotate_angles_z
from .pointnet2 import build_plan, collate_plans
from .unet import padded_size, prepare_xyz, subsample

FORMAT_VERSION = 1

PREHENSILE_KEYS = {
    "points": ((-1, 3), np.float32), "grasp_positive": ((-1,), np.bool_), "grasp_center": ((-1, 3), np.float32),
    "grasp_angles": ((-1, 3), np.float32), "grasp_width": ((-1,), np.float32), "grasp_score": ((-1,), np.float32),
    "suction_positive": ((-1,), np.bool_), "suction_angles": ((-1, 3), np.float32), "suction_score": ((-1,), np.float32),
}
SEGMENTATION_KEYS = {
    "xyz_image": ((-1, -1, 3), np.float32), "valid": ((-1, -1), np.bool_), "fg_label": ((-1, -1), np.uint8),
    "instance": ((-1, -1), np.int32), "center_offset": ((-1, -1, 3), np.float32),
}


class SampleFormatError(ValueError):
    """A sample file is malformed; the message names the file and the key."""


def _check_arrays(arrays: dict, spec: dict, where: str) -> None:
    n_ref: dict[int, int] = {}
    for key, (shape, _) in spec.items():
        if key not in arrays:
            raise SampleFormatError(f"{where}: missing key {key!r}")
        a = arrays[key]
        if a.ndim != len(shape) or any(s != -1 and s != d for s, d in zip(shape, a.shape)):
            raise SampleFormatError(f"{where}: {key} has shape {a.shape}, expected {tuple('N' if s == -1 else s for s in shape)}")
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            raise SampleFormatError(f"{where}: {key} holds NaN or inf")
        # the leading dims must agree within a family (N for points, H x W for images)
        for i, s in enumerate(shape):
            if s == -1:
                ref = n_ref.setdefault(i, a.shape[i])
                if ref != a.shape[i]:
                    raise SampleFormatError(f"{where}: {key} has shape {a.shape}, inconsistent with the other arrays")


def validate_sample(arrays: dict, where: str = "sample", parts: tuple[str, ...] = ("prehensile", "segmentation")) -> None:
    """Raise SampleFormatError unless ``arrays`` is a complete version-1 sample (of the ``parts`` asked for)."""
    if int(np.asarray(arrays.get("format_version", -1))) != FORMAT_VERSION:
        raise SampleFormatError(f"{where}: format_version must be {FORMAT_VERSION}")
    if "prehensile" in parts:
        _check_arrays(arrays, PREHENSILE_KEYS, where)
    if "segmentation" in parts:
        _check_arrays(arrays, SEGMENTATION_KEYS, where)


def write_sample(path: str | Path, arrays: dict) -> Path:
    """Validate and write a sample (dtypes cast to the format's), atomically."""
    out = {"format_version": np.asarray(FORMAT_VERSION)}
    for key, (_, dt) in {**PREHENSILE_KEYS, **SEGMENTATION_KEYS}.items():
        if key in arrays:
            out[key] = np.asarray(arrays[key]).astype(dt)
    if "cloud_pixel" in arrays:
        out["cloud_pixel"] = np.asarray(arrays["cloud_pixel"], dtype=np.int32)
    validate_sample(out, str(path))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")  # atomic: a reader never sees half a file
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **out)
    os.replace(tmp, path)
    return path


def read_sample(path: str | Path, parts: tuple[str, ...] = ("prehensile", "segmentation")) -> dict:
    """The validated arrays of a sample file; ``parts``: read only the prehensile (cloud) or the
    segmentation (image) arrays (the archive decompresses each key on access)."""
    keys = {"format_version", "cloud_pixel"}
    if "prehensile" in parts:
        keys |= set(PREHENSILE_KEYS)
    if "segmentation" in parts:
        keys |= set(SEGMENTATION_KEYS)
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files if k in keys}
    except (OSError, ValueError, EOFError) as e:
        raise SampleFormatError(f"{path}: cannot read sample ({e})") from None
    validate_sample(arrays, str(path), parts)
    return arrays


def sample_from_labels(points, grasp_positive, grasp_pose, grasp_width, grasp_score, suction_positive,
                       suction_pose, suction_score, xyz_image, valid, seg, object_centers,
                       cloud_pixel=None, symmetric: bool = True, suction_yaw: float | None = 0.0) -> dict:
    """A sample dict from pose-level labels.

    ``grasp_pose`` / ``suction_pose``: (N, 4, 4) T_world_tcp per point (ignored where not positive);
    ``seg``: (H, W) int (0 background, 1 table, 2.. objects); ``object_centers``: (K, 3) [m] centre of
    the object with seg value k + 2. ``symmetric``: fold grasp theta3 (parallel jaws); ``suction_yaw``:
    the theta3 [rad] every suction target gets (a cup is free about its axis; None keeps the labels').
    """
    g_ctr, g_ang = params_from_pose(np.asarray(grasp_pose), symmetric=symmetric)
    _, s_ang = params_from_pose(np.asarray(suction_pose))
    if suction_yaw is not None:
        s_ang[..., 2] = suction_yaw
    seg = np.asarray(seg)
    xyz = np.where(np.asarray(valid)[..., None], np.nan_to_num(np.asarray(xyz_image, dtype=np.float32)), 0.0)
    inst = np.where(seg >= 2, seg - 1, 0).astype(np.int32)
    fg = np.clip(seg, 0, 2).astype(np.uint8)
    centers = np.asarray(object_centers, dtype=np.float64).reshape(-1, 3)
    off = np.zeros_like(xyz, dtype=np.float32)
    obj = inst > 0
    off[obj] = (centers[inst[obj] - 1] - xyz[obj]).astype(np.float32)
    out = dict(points=points, grasp_positive=grasp_positive, grasp_center=g_ctr, grasp_angles=g_ang,
               grasp_width=grasp_width, grasp_score=grasp_score, suction_positive=suction_positive,
               suction_angles=s_ang, suction_score=suction_score, xyz_image=xyz, valid=valid, fg_label=fg,
               instance=inst, center_offset=off)
    if cloud_pixel is not None:
        out["cloud_pixel"] = cloud_pixel
    return out


def list_samples(data_dir: str | Path) -> list[Path]:
    """The ``*.npz`` sample files under ``data_dir`` (recursively), sorted."""
    files = sorted(Path(data_dir).rglob("*.npz"))
    if not files:
        raise SampleFormatError(f"{data_dir}: no .npz samples found")
    return files


def split_files(files: list[Path], val_fraction: float) -> tuple[list[Path], list[Path]]:
    """Deterministic train/validation split by a hash of the file name (stable when files are added)."""
    import zlib

    if val_fraction <= 0 or len(files) < 2:
        return list(files), []
    val = [f for f in files if (zlib.crc32(f.name.encode()) % 1000) < val_fraction * 1000]
    if not val:
        val = [files[-1]]
    if len(val) == len(files):
        val = val[:1]
    train = [f for f in files if f not in set(val)]
    return train, val


# ------------------------------------------------------------------------------------------------
# Prehensile
# ------------------------------------------------------------------------------------------------
def prehensile_targets(arrays: dict, points: np.ndarray, coding: PrehensileCoding) -> dict:
    """Bin/residual targets (numpy) of a sample's points (targets are relative to ``points``)."""
    g_vals = np.concatenate([arrays["grasp_center"] - points, arrays["grasp_width"][:, None], arrays["grasp_angles"]], axis=1)
    g_bins, g_res = encode_params(coding.grasp, g_vals)
    s_bins, s_res = encode_params(coding.suction, arrays["suction_angles"])
    return {"grasp": {"positive": arrays["grasp_positive"].astype(bool), "bins": g_bins, "res": g_res,
                      "score": arrays["grasp_score"].astype(np.float32)},
            "suction": {"positive": arrays["suction_positive"].astype(bool), "bins": s_bins, "res": s_res,
                        "score": arrays["suction_score"].astype(np.float32)}}


def resample_points(arrays: dict, n: int, rng: np.random.Generator | None) -> dict:
    """The prehensile arrays at exactly ``n`` points (random subset, or repeats when fewer)."""
    N = len(arrays["points"])
    if N == n:
        return arrays
    r = rng if rng is not None else np.random.default_rng(0)
    idx = r.choice(N, size=n, replace=N < n)
    return {k: (arrays[k][idx] if k in PREHENSILE_KEYS else arrays[k]) for k in arrays}


def rotate_about_z(arrays: dict, phi: float, symmetric: bool) -> dict:
    """The prehensile arrays with the scene turned by ``phi`` [rad] about the vertical through the cloud's centroid."""
    c, s = math.cos(phi), math.sin(phi)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]], dtype=np.float32)
    pivot = arrays["points"].mean(axis=0) * np.array([1, 1, 0], dtype=np.float32)
    out = dict(arrays)
    out["points"] = ((arrays["points"] - pivot) @ R.T + pivot).astype(np.float32)
    out["grasp_center"] = ((arrays["grasp_center"] - pivot) @ R.T + pivot).astype(np.float32)
    out["grasp_angles"] = rotate_angles_z(arrays["grasp_angles"], phi, symmetric).astype(np.float32)
    out["suction_angles"] = rotate_angles_z(arrays["suction_angles"], phi, False).astype(np.float32)
    return out


class PrehensileDataset(Dataset):
    """Samples -> (SamplingPlan, targets). ``augment``: random turn about z and 1 mm jitter of the input points."""

    def __init__(self, files: list[Path], net_cfg, coding: PrehensileCoding, augment: bool = False, seed: int = 0):
        self.files = list(files)
        self.net_cfg = net_cfg
        self.coding = coding
        self.augment = augment
        self.seed = seed
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, i: int):
        arrays = read_sample(self.files[i], ("prehensile",))
        rng = np.random.default_rng([self.seed, self.epoch, i]) if self.augment else None
        arrays = resample_points(arrays, self.net_cfg.num_points, rng)
        start = 0
        if rng is not None:
            arrays = rotate_about_z(arrays, float(rng.uniform(-math.pi, math.pi)), self.coding.grasp_symmetric)
            arrays["points"] = (arrays["points"] + rng.normal(0, 0.001, arrays["points"].shape)).astype(np.float32)
            start = int(rng.integers(len(arrays["points"])))
        points = arrays["points"].astype(np.float32)
        plan = build_plan(points, self.net_cfg, start_idx=start)
        return plan, prehensile_targets(arrays, points, self.coding)


def collate_prehensile(batch):
    """(BatchedPlan, targets as tensors with the B * N rows of the plan)."""
    plans = [b[0] for b in batch]
    targets = {}
    for head in ("grasp", "suction"):
        targets[head] = {k: torch.from_numpy(np.concatenate([b[1][head][k] for b in batch])) for k in batch[0][1][head]}
    return collate_plans(plans), targets


# ------------------------------------------------------------------------------------------------
# Segmentation
# ------------------------------------------------------------------------------------------------
def segmentation_inputs(arrays: dict, seg_cfg) -> dict:
    """Network input and targets (numpy) at the network's resolution (subsampled, zero-padded)."""
    x, ok, _ = prepare_xyz(arrays["xyz_image"], seg_cfg, arrays["valid"])
    h, w = ok.shape
    hp, wp = padded_size(h, w)
    s = seg_cfg.input_stride

    def pad(a, fill=0):
        out = np.full((hp, wp) + a.shape[2:], fill, dtype=a.dtype)
        out[:h, :w] = a
        return out

    fg = subsample(arrays["fg_label"], s).astype(np.int64)
    if seg_cfg.num_classes == 2:
        fg = (fg == 2).astype(np.int64)
    fg = np.where(ok, fg, 0)
    inst = np.where(ok, subsample(arrays["instance"], s), 0).astype(np.int64)
    off = np.where(ok[..., None], subsample(arrays["center_offset"], s), 0.0).astype(np.float32)
    return {"input": x, "valid": pad(ok, False), "fg_label": pad(fg), "instance": pad(inst),
            "center_offset": pad(off).transpose(2, 0, 1).copy()}


class SegmentationDataset(Dataset):
    """Samples -> dict of tensors: ``input`` (3, Hp, Wp), ``valid``, ``fg_label``, ``instance`` (Hp, Wp),
    ``center_offset`` (3, Hp, Wp)."""

    def __init__(self, files: list[Path], seg_cfg):
        self.files = list(files)
        self.seg_cfg = seg_cfg
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, i: int) -> dict:
        arrays = read_sample(self.files[i], ("segmentation",))
        return {k: torch.from_numpy(v) for k, v in segmentation_inputs(arrays, self.seg_cfg).items()}
