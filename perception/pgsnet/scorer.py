"""``LearnedScorer``: the trained PGS models on a sensor capture, as plain proposals.

Input: anything with ``cloud`` (N x 3 world points [m]) and ``xyz_world`` (H x W x 3 organized world
XYZ [m], NaN or 0 where invalid), optionally ``valid`` (H x W) and ``cloud_pixel`` (N x 2 row, col) —
the sensor's ``Capture`` or a dict with those keys. Output (:class:`LearnedProposals`), in the
``Scorer``'s format: grasps (TCP pose T_world_tcp 4 x 4, opening width [m], score), suctions (TCP pose
at the cup-face centre, score), instances (id, centroid [m], indices of the cloud points), and the
instance map. Pushes are not the network's: the proposal layer derives them from the instances.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy.ndimage import binary_dilation, maximum_filter, minimum_filter
from scipy.spatial import cKDTree

from executive.config import NetworkConfig

from .bins import PrehensileCoding
from .meanshift import cluster_centres
from .pointnet2 import build_plan, collate_plans
from .prehensile import decode_grasps, decode_suctions, pose_nms
from .train import load_model
from .unet import prepare_xyz

PREHENSILE_FILE = "prehensile.pt"
SEGMENTATION_FILE = "segmentation.pt"


@dataclass
class LoadedModels:
    """The two trained models (either may be None) with the network configs they were built from."""

    prehensile: torch.nn.Module | None
    segmentation: torch.nn.Module | None
    prehensile_cfg: NetworkConfig | None
    segmentation_cfg: NetworkConfig | None
    info: dict = field(default_factory=dict)


def load_models(model_dir: str | Path, device: str = "cpu", require: tuple[str, ...] = ("prehensile", "segmentation")) -> LoadedModels:
    """Models from ``model_dir`` (``prehensile.pt``, ``segmentation.pt`` as written by training)."""
    model_dir = Path(model_dir)
    out = LoadedModels(None, None, None, None, {})
    for kind, name in (("prehensile", PREHENSILE_FILE), ("segmentation", SEGMENTATION_FILE)):
        path = model_dir / name
        if not path.exists():
            if kind in require:
                raise FileNotFoundError(f"{model_dir}: no {name} (a model directory holds {PREHENSILE_FILE} and {SEGMENTATION_FILE})")
            continue
        model, ncfg, info = load_model(path, device)
        setattr(out, kind, model)
        setattr(out, f"{kind}_cfg", ncfg)
        out.info[kind] = info
    return out


@dataclass(frozen=True)
class LearnedProposals:
    """Proposals of one capture. Poses are T_world_tcp (z = approach; gripper y = closing direction)."""

    grasp_poses: np.ndarray  # (G, 4, 4)
    grasp_widths: np.ndarray  # (G,) [m]
    grasp_scores: np.ndarray  # (G,) in [0, 1]: positivity x predicted quality, best first
    suction_poses: np.ndarray  # (S, 4, 4)
    suction_scores: np.ndarray  # (S,) in [0, 1]: positivity x predicted quality, best first
    instances: tuple[dict, ...]  # {"id": int, "centroid": (3,) [m], "points": (k,) cloud indices}
    instance_map: np.ndarray | None  # (H, W) int32, 0 = no object, else the instance id
    timings_ms: dict

    def to_json(self) -> dict:
        """``proposals.json``-shaped plain data (INTERFACES.md); ``pushes`` left empty."""
        from robot.transforms import matrix_to_quat_wxyz

        def pose(T):
            return {"xyz": [float(v) for v in T[:3, 3]], "quat": [float(v) for v in matrix_to_quat_wxyz(T[:3, :3])]}

        return {
            "grasps": [{"pose": pose(T), "width": float(w), "score": float(s)}
                       for T, w, s in zip(self.grasp_poses, self.grasp_widths, self.grasp_scores)],
            "suctions": [{"pose": pose(T), "score": float(s)} for T, s in zip(self.suction_poses, self.suction_scores)],
            "instances": [{"id": int(i["id"]), "centroid": [float(v) for v in i["centroid"]],
                           "points": [int(v) for v in i["points"]]} for i in self.instances],
            "pushes": [],
        }


def _get(capture, name, default=None):
    if isinstance(capture, dict):
        return capture.get(name, default)
    return getattr(capture, name, default)


class LearnedScorer:
    """The learned PGS scorer. ``models``: a LoadedModels or a model directory; inference settings from
    ``inference_cfg`` (an InferenceConfig; default: the prehensile model's own network config).
    A positive ``num_threads`` there is applied with ``torch.set_num_threads`` (process-wide)."""

    match_dist_m = 0.015  # [m] a point takes a labelled pixel's instance only within this distance of its point

    def __init__(self, models: LoadedModels | str | Path, inference_cfg=None, device: str = "cpu"):
        self.models = models if isinstance(models, LoadedModels) else load_models(models, device)
        self.device = torch.device(device)
        base = self.models.prehensile_cfg or self.models.segmentation_cfg
        if base is None:
            raise ValueError("LearnedScorer needs at least one model")
        self.inference = inference_cfg or base.inference
        if self.inference.num_threads > 0:
            torch.set_num_threads(self.inference.num_threads)
        self.coding = PrehensileCoding.from_config(self.models.prehensile_cfg.bins) if self.models.prehensile_cfg else None

    # -- prehensile ---------------------------------------------------------------------------
    @torch.inference_mode()
    def prehensile(self, cloud: np.ndarray) -> dict:
        """Decoded, NMS-thinned grasps and suctions of a world cloud (N, 3) [m]."""
        m, ncfg, inf = self.models.prehensile, self.models.prehensile_cfg, self.inference
        cloud = np.ascontiguousarray(cloud, dtype=np.float32)
        t0 = time.perf_counter()
        plan = collate_plans([build_plan(cloud, ncfg.prehensile)]).to(self.device)
        t1 = time.perf_counter()
        out = m(plan)
        t2 = time.perf_counter()
        g = decode_grasps(out, cloud, self.coding, inf.grasp_threshold)
        s = decode_suctions(out, cloud, self.coding, inf.suction_threshold)
        gk = pose_nms(g.poses, g.scores, inf.nms_distance_m, inf.nms_angle_rad, inf.max_grasps, symmetric_y=True)
        sk = pose_nms(s.poses, s.scores, inf.nms_distance_m, inf.nms_angle_rad, inf.max_suctions)
        t3 = time.perf_counter()
        return {"grasp_poses": g.poses[gk], "grasp_widths": g.widths[gk], "grasp_scores": g.scores[gk],
                "suction_poses": s.poses[sk], "suction_scores": s.scores[sk],
                "timings_ms": {"plan": 1e3 * (t1 - t0), "prehensile_net": 1e3 * (t2 - t1), "decode": 1e3 * (t3 - t2)}}

    # -- segmentation -------------------------------------------------------------------------
    @torch.inference_mode()
    def segment(self, xyz_world: np.ndarray, valid: np.ndarray | None = None) -> dict:
        """Instance map (H, W) int32 at the input resolution, from the U-Net and mean shift."""
        m, ncfg = self.models.segmentation, self.models.segmentation_cfg
        scfg, ms = ncfg.segmentation, ncfg.meanshift
        t0 = time.perf_counter()
        x, ok, _ = prepare_xyz(xyz_world, scfg, valid)
        out = m(torch.from_numpy(x)[None].to(self.device))
        t1 = time.perf_counter()
        h, w = ok.shape
        fg = out["fg_logits"][0, :, :h, :w].argmax(dim=0).cpu().numpy()
        offsets = out["offsets"][0, :, :h, :w].permute(1, 2, 0).cpu().numpy()
        s = scfg.input_stride
        xyz_low = np.nan_to_num(np.asarray(xyz_world, dtype=np.float32)[::s, ::s])
        obj = (fg == scfg.num_classes - 1) & ok
        labels_low = np.zeros((h, w), dtype=np.int32)
        if obj.any():
            votes = xyz_low[obj] + offsets[obj]
            lab, _ = cluster_centres(votes, ms.bandwidth_m, ms.kernel, ms.max_iters, ms.num_seeds, ms.min_instance_pixels)
            labels_low[obj] = lab
        t2 = time.perf_counter()
        # back to the input resolution: pixels in and around the predicted objects' blocks take the label
        # of the nearest point the network saw (objects or table), within match_dist_m; no bleeding
        # across depth edges, and the side faces between two sampled rows are recovered
        xyz_full = np.asarray(xyz_world, dtype=np.float32)
        H, W = xyz_full.shape[:2]
        full = np.zeros((H, W), dtype=np.int32)
        if obj.any() and labels_low.any():
            lab_ok = np.where(ok, labels_low, -1)
            near_obj = binary_dilation(labels_low > 0, iterations=1)
            # blocks whose 3 x 3 neighbourhood is one object: their pixels are that object; the others
            # (object borders, depth edges) take the nearest seen point's label
            uniform = (maximum_filter(lab_ok, size=3) == minimum_filter(lab_ok, size=3)) & (labels_low > 0)

            def up(a):  # block image -> pixels
                return np.repeat(np.repeat(a, s, axis=0), s, axis=1)[:H, :W]

            def usable(r, c):
                p = xyz_full[r, c]
                good = np.isfinite(p).all(axis=1) & (np.abs(p).sum(axis=1) > 0)
                if valid is not None:
                    good &= np.asarray(valid, dtype=bool)[r, c]
                return good

            r, c = np.nonzero(up(uniform))
            g = usable(r, c)
            full[r[g], c[g]] = labels_low[r[g] // s, c[g] // s]
            r, c = np.nonzero(up(near_obj & ~uniform))
            g = usable(r, c)
            r, c = r[g], c[g]
            if len(r):
                d, i = cKDTree(xyz_low[ok]).query(xyz_full[r, c], k=1)
                full[r, c] = np.where(d <= self.match_dist_m, labels_low[ok][i], 0)
        t3 = time.perf_counter()
        return {"grasp_poses": g.poses[gk], "grasp_widths": g.widths[gk], "grasp_scores": g.scores[gk],
                "suction_poses": s.poses[sk], "suction_scores": s.scores[sk],
                "timings_ms": {"plan": 1e3 * (t1 - t0), "prehensile_net": 1e3 * (t2 - t1), "decode": 1e3 * (t3 - t2)}}

    # -- segmentation -------------------------------------------------------------------------
    @torch.inference_mode()
    def segment(self, xyz_world: np.ndarray, valid: np.ndarray | None = None) -> dict:
        """Instance map (H, W) int32 at the input resolution, from the U-Net and mean shift."""
        m, ncfg = self.models.segmentation, self.models.segmentation_cfg
        scfg, ms = ncfg.segmentation, ncfg.meanshift
        t0 = time.perf_counter()
        x, ok, _ = prepare_xyz(xyz_world, scfg, valid)
        out = m(torch.from_numpy(x)[None].to(self.device))
        t1 = time.perf_counter()
        h, w = ok.shape
        fg = out["fg_logits"][0, :, :h, :w].argmax(dim=0).cpu().numpy()
        offsets = out["offsets"][0, :, :h, :w].permute(1, 2, 0).cpu().numpy()
        s = scfg.input_stride
        xyz_low = np.nan_to_num(np.asarray(xyz_world, dtype=np.float32)[::s, ::s])
        obj = (fg == scfg.num_classes - 1) & ok
        labels_low = np.zeros((h, w), dtype=np.int32)
        if obj.any():
            votes = xyz_low[obj] + offsets[obj]
            lab, _ = cluster_centres(votes, ms.bandwidth_m, ms.kernel, ms.max_iters, ms.num_seeds, ms.min_instance_pixels)
            labels_low[obj] = lab
        t2 = time.perf_counter()
        # back to the input resolution: pixels in and around the predicted objects' blocks take the label
        # of the nearest point the network saw (objects or table), within match_dist_m; no bleeding
        # across depth edges, and the side faces between two sampled rows are recovered
        xyz_full = np.nan_to_num(np.asarray(xyz_world, dtype=np.float32))
        H, W = xyz_full.shape[:2]
        rows = np.minimum(np.arange(H) // s, h - 1)
        cols = np.minimum(np.arange(W) // s, w - 1)
        full = np.zeros((H, W), dtype=np.int32)
        if obj.any() and labels_low.any():
            lab_ok = np.where(ok, labels_low, -1)
            near_obj = binary_dilation(labels_low > 0, iterations=1)
            # blocks whose 3 x 3 neighbourhood is one object: their pixels are that object; the others
            # (object borders, depth edges) take the nearest seen point's label
            uniform = (maximum_filter(lab_ok, size=3) == minimum_filter(lab_ok, size=3)) & (labels_low > 0)
            pix_ok = np.isfinite(np.asarray(xyz_world)).all(axis=-1) & (np.abs(xyz_full).sum(axis=-1) > 0)
            if valid is not None:
                pix_ok &= np.asarray(valid, dtype=bool)
            block = (rows[:, None], cols[None, :])
            inner = uniform[block] & pix_ok
            full[inner] = labels_low[block][inner]
            r, c = np.nonzero(near_obj[block] & ~uniform[block] & pix_ok)
            if len(r):
                d, i = cKDTree(xyz_low[ok]).query(xyz_full[r, c], k=1)
                full[r, c] = np.where(d <= self.match_dist_m, labels_low[ok][i], 0)
        t3 = time.perf_counter()
        return {"instance_map": full, "instance_map_low": np.where(ok, labels_low, -1), "xyz_low": xyz_low,
                "timings_ms": {"segmentation_net": 1e3 * (t1 - t0), "meanshift": 1e3 * (t2 - t1),
                               "label_transfer": 1e3 * (t3 - t2)}}

    def instances_of_cloud(self, cloud: np.ndarray, seg: dict, cloud_pixel: np.ndarray | None) -> tuple[dict, ...]:
        """Instances as (id, centroid [m], cloud point indices): by ``cloud_pixel`` in the instance map
        when given, else by the nearest valid pixel the network saw (within ``match_dist_m``)."""
        if cloud_pixel is not None:
            cp = np.asarray(cloud_pixel, dtype=np.int64)
            lab = seg["instance_map"][cp[:, 0], cp[:, 1]]
        else:
            low = seg["instance_map_low"]
            m = low >= 0
            lab = np.zeros(len(cloud), dtype=np.int32)
            if m.any():
                d, i = cKDTree(seg["xyz_low"][m]).query(cloud, k=1)
                lab = np.where(d <= self.match_dist_m, low[m][i], 0)
        out = []
        for k in np.unique(lab[lab > 0]):
            idx = np.flatnonzero(lab == k)
            out.append({"id": int(k), "centroid": np.asarray(cloud, dtype=np.float64)[idx].mean(axis=0), "points": idx})
        return tuple(out)

    def score(self, capture) -> LearnedProposals:
        """All proposals of a capture (or a dict with ``cloud``, ``xyz_world``[, ``valid``, ``cloud_pixel``])."""
        cloud = np.asarray(_get(capture, "cloud"), dtype=np.float32)
        xyz = _get(capture, "xyz_world")
        timings: dict = {}
        if self.models.prehensile is not None:
            pre = self.prehensile(cloud)
            timings.update(pre.pop("timings_ms"))
        else:
            pre = {"grasp_poses": np.zeros((0, 4, 4)), "grasp_widths": np.zeros(0), "grasp_scores": np.zeros(0),
                   "suction_poses": np.zeros((0, 4, 4)), "suction_scores": np.zeros(0)}
        instances: tuple = ()
        inst_map = None
        if self.models.segmentation is not None and xyz is not None:
            seg = self.segment(np.asarray(xyz), _get(capture, "valid"))
            timings.update(seg["timings_ms"])
            instances = self.instances_of_cloud(cloud, seg, _get(capture, "cloud_pixel"))
            inst_map = seg["instance_map"]
        return LearnedProposals(pre["grasp_poses"], pre["grasp_widths"], pre["grasp_scores"], pre["suction_poses"],
                                pre["suction_scores"], instances, inst_map, timings)
