"""``LearnedScorer``: the trained PGS models as a :class:`perception.scorer.Scorer` for the executive.

:meth:`LearnedScorer.segment` runs the U-Net on the observation's organized XYZ image and groups the
predicted centre votes by mean shift; every cloud point takes the instance of its pixel (or of the
nearest labelled point the network saw). :meth:`LearnedScorer.score` runs the PointNet++ grasp and
suction heads on the cloud and returns :class:`perception.scorer.Proposals`: grasps (TCP pose
T_world_tcp 4 x 4, opening width [m], score = positivity x predicted quality, the instance of the
proposing point), suctions (TCP pose at the cup-face centre, score, instance, point; only those within
``proposals.suction.max_lever`` of their instance's centroid, as the analytic scorer), the
segmentation's instances, and pushes from the same rule-based generator the analytic scorer uses
(``perception.push_proposals`` through :class:`perception.scorer.AnalyticScorer`), given a reach test.

The lower-level :meth:`LearnedScorer.predict` takes anything with ``cloud`` (N x 3 world points [m])
and ``xyz_world`` (H x W x 3, NaN or 0 where invalid), optionally ``valid`` and ``cloud_pixel`` (a
``Capture`` or a dict) and returns the raw :class:`LearnedProposals`.

The shipped weights live in :data:`SHIPPED_WEIGHTS` (``perception/pgsnet/weights``, installed with the
package); their model card is ``MODEL_CARD.md`` there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy.ndimage import binary_dilation, maximum_filter, minimum_filter
from scipy.spatial import cKDTree

from executive.config import NetworkConfig, PgsConfig
from perception.geometry import voxel_downsample
from perception.grasp_proposals import GraspProposals, whole_hand_free
from perception.observation import Observation
from perception.scorer import AnalyticScorer, Proposals, Reachable, Scorer, as_observation, within_lever
from perception.segmentation import TABLE, Instance, Segmentation, table_mask
from perception.suction_proposals import SuctionProposals, ring_projector, seal_scores

from .bins import PrehensileCoding
from .meanshift import cluster_centres
from .pointnet2 import build_plan, collate_plans
from .prehensile import decode_grasps, decode_suctions, pose_nms
from .train import load_model
from .unet import prepare_xyz

#: The weights shipped with the package (``pgs clear --scorer learned`` and ``pgs eval`` default to them).
SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights"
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


class ModelLoadError(ValueError):
    """The learned scorer's weights cannot be loaded; the message is one line."""


class LearnedScorer(Scorer):
    """The learned PGS scorer (a :class:`perception.scorer.Scorer`).

    Args:
        models: a :class:`LoadedModels` or a model directory (``prehensile.pt``, ``segmentation.pt``).
        inference_cfg: an InferenceConfig (default: the prehensile model's own network config's); a
            positive ``num_threads`` there is applied with ``torch.set_num_threads`` (process-wide).
        device: ``cpu`` | ``cuda``.
        cfg: the run's settings for what is not the network's (tools per arm, table, push rules, table
            plane fit); default the shipped config.
    """

    name = "learned"
    match_dist_m = 0.015  # [m] a point takes a labelled pixel's instance only within this distance of its point
    instance_reach_m = 0.015  # [m] a proposal off every instance joins the nearest instance point within this

    def __init__(self, models: LoadedModels | str | Path, inference_cfg=None, device: str = "cpu",
                 cfg: PgsConfig | None = None):
        self.models = models if isinstance(models, LoadedModels) else load_models(models, device)
        self.device = torch.device(device)
        base = self.models.prehensile_cfg or self.models.segmentation_cfg
        if base is None:
            raise ValueError("LearnedScorer needs at least one model")
        self.inference = inference_cfg or base.inference
        if self.inference.num_threads > 0:
            torch.set_num_threads(self.inference.num_threads)
        self.coding = PrehensileCoding.from_config(self.models.prehensile_cfg.bins) if self.models.prehensile_cfg else None
        if cfg is None:
            from executive.config import load_config

            cfg = load_config()
        self.cfg = cfg
        self.rules = AnalyticScorer(cfg)  # push generation, tools and table (the same rules as the analytic scorer)
        self.last_segment_timings_ms: dict[str, float] = {}  # the stages of the latest segment() call

    @classmethod
    def load(cls, cfg: PgsConfig, model_dir: str | Path | None = None, device: str | None = None) -> "LearnedScorer":
        """The scorer with the weights in ``model_dir`` (default: :data:`SHIPPED_WEIGHTS`), inference
        settings from ``cfg.network.inference``, on ``device`` (default ``cfg.network.device``).

        Raises :class:`ModelLoadError` (one line) when the directory lacks a model or a file is not one.
        """
        model_dir = Path(model_dir) if model_dir is not None else SHIPPED_WEIGHTS
        device = device or cfg.network.device
        if device == "cuda" and not torch.cuda.is_available():
            raise ModelLoadError("device cuda: this torch build sees no CUDA device (valid here: cpu)")
        try:
            models = load_models(model_dir, device)
        except FileNotFoundError as e:
            raise ModelLoadError(str(e)) from None
        except (ValueError, RuntimeError, KeyError) as e:
            raise ModelLoadError(f"{model_dir}: cannot load the models ({str(e).splitlines()[0]})") from None
        return cls(models, cfg.network.inference, device, cfg)

    # -- prehensile ---------------------------------------------------------------------------
    @torch.inference_mode()
    def prehensile(self, cloud: np.ndarray, grasp_pool: int = 1) -> dict:
        """Decoded, NMS-thinned grasps and suctions of a world cloud (N, 3) [m], best first, with the
        index of the cloud point that proposed each (``*_points``) and every point's suction
        confidence (``point_suction``, (N,)). ``grasp_pool`` x ``max_grasps`` grasps are kept (for a
        later test that drops some)."""
        m, ncfg, inf = self.models.prehensile, self.models.prehensile_cfg, self.inference
        cloud = np.ascontiguousarray(cloud, dtype=np.float32)
        t0 = time.perf_counter()
        plan = collate_plans([build_plan(cloud, ncfg.prehensile)]).to(self.device)
        t1 = time.perf_counter()
        out = m(plan)
        t2 = time.perf_counter()
        g = decode_grasps(out, cloud, self.coding, inf.grasp_threshold)
        s = decode_suctions(out, cloud, self.coding, inf.suction_threshold)
        gk = pose_nms(g.poses, g.scores, inf.nms_distance_m, inf.nms_angle_rad, inf.max_grasps * grasp_pool, symmetric_y=True)
        sk = pose_nms(s.poses, s.scores, inf.nms_distance_m, inf.nms_angle_rad, inf.max_suctions)
        sh = out["suction"]
        point_suction = (torch.sigmoid(sh["logit"]) * torch.sigmoid(sh["score_logit"])).cpu().numpy().astype(np.float64)
        t3 = time.perf_counter()
        return {"grasp_poses": g.poses[gk], "grasp_widths": g.widths[gk], "grasp_scores": g.scores[gk],
                "grasp_points": g.point_idx[gk], "suction_poses": s.poses[sk], "suction_scores": s.scores[sk],
                "suction_points": s.point_idx[sk], "point_suction": point_suction,
                "timings_ms": {"plan": 1e3 * (t1 - t0), "prehensile_net": 1e3 * (t2 - t1), "decode": 1e3 * (t3 - t2)}}

    # -- segmentation -------------------------------------------------------------------------
    @torch.inference_mode()
    def segment_image(self, xyz_world: np.ndarray, valid: np.ndarray | None = None, pixels: np.ndarray | None = None) -> dict:
        """Instance map (H, W) int32 at the input resolution (0: no object, 1..K), from the U-Net and
        mean shift; with ``pixels`` (N, 2) (row, col) only those pixels are labelled (``pixel_instance``
        (N,), the same rule, no full-resolution map: faster)."""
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
        if pixels is not None:
            lab = self._transfer_at(np.asarray(pixels, dtype=np.int64), labels_low, ok, xyz_world, xyz_low, valid, s)
            return {"instance_map": None, "pixel_instance": lab, "instance_map_low": np.where(ok, labels_low, -1),
                    "xyz_low": xyz_low, "timings_ms": {"segmentation_net": 1e3 * (t1 - t0), "meanshift": 1e3 * (t2 - t1),
                                                       "label_transfer": 1e3 * (time.perf_counter() - t2)}}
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

    def _transfer_at(self, pix: np.ndarray, labels_low: np.ndarray, ok: np.ndarray, xyz_world, xyz_low: np.ndarray,
                     valid, s: int) -> np.ndarray:
        """:meth:`segment_image`'s label transfer at the given pixels (N, 2) only: (N,) instance ids."""
        h, w = ok.shape
        out = np.zeros(len(pix), dtype=np.int32)
        if len(pix) == 0 or not labels_low.any():
            return out
        lab_ok = np.where(ok, labels_low, -1)
        near_obj = binary_dilation(labels_low > 0, iterations=1)
        uniform = (maximum_filter(lab_ok, size=3) == minimum_filter(lab_ok, size=3)) & (labels_low > 0)
        r, c = pix[:, 0], pix[:, 1]
        p = np.asarray(xyz_world, dtype=np.float32)[r, c]
        good = np.isfinite(p).all(axis=1) & (np.abs(np.nan_to_num(p)).sum(axis=1) > 0)
        if valid is not None:
            good &= np.asarray(valid, dtype=bool)[r, c]
        br, bc = np.minimum(r // s, h - 1), np.minimum(c // s, w - 1)
        inner = good & uniform[br, bc]
        out[inner] = labels_low[br[inner], bc[inner]]
        edge = np.flatnonzero(good & near_obj[br, bc] & ~uniform[br, bc])
        if len(edge):
            d, i = cKDTree(xyz_low[ok]).query(p[edge], k=1)
            out[edge] = np.where(d <= self.match_dist_m, labels_low[ok][i], 0)
        return out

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

    def predict(self, capture) -> LearnedProposals:
        """All proposals of a capture (or a dict with ``cloud``, ``xyz_world``[, ``valid``, ``cloud_pixel``])."""
        cloud = np.asarray(_get(capture, "cloud"), dtype=np.float32)
        xyz = _get(capture, "xyz_world")
        timings: dict = {}
        if self.models.prehensile is not None:
            pre = self.prehensile(cloud)
            timings.update(pre.pop("timings_ms"))
            for k in ("grasp_points", "suction_points", "point_suction"):
                pre.pop(k)
        else:
            pre = {"grasp_poses": np.zeros((0, 4, 4)), "grasp_widths": np.zeros(0), "grasp_scores": np.zeros(0),
                   "suction_poses": np.zeros((0, 4, 4)), "suction_scores": np.zeros(0)}
        instances: tuple = ()
        inst_map = None
        if self.models.segmentation is not None and xyz is not None:
            seg = self.segment_image(np.asarray(xyz), _get(capture, "valid"))
            timings.update(seg["timings_ms"])
            instances = self.instances_of_cloud(cloud, seg, _get(capture, "cloud_pixel"))
            inst_map = seg["instance_map"]
        return LearnedProposals(pre["grasp_poses"], pre["grasp_widths"], pre["grasp_scores"], pre["suction_poses"],
                                pre["suction_scores"], instances, inst_map, timings)

    # -- the Scorer interface --------------------------------------------------------------------
    @property
    def needs_object_ids(self) -> bool:
        # Only the fallback without the segmentation model can be the oracle's.
        return self.models.segmentation is None and self.rules.needs_object_ids

    def segment(self, obs) -> Segmentation:
        """Instances of an observation from the U-Net (method ``learned``): per-point labels (instance
        ids 0, 1, ... by decreasing size; :data:`~perception.segmentation.TABLE` elsewhere) and the fitted
        table plane (labels at the cloud's pixels only: no per-pixel map). An observation without an organized XYZ image (a bare cloud)
        or a scorer without the segmentation model falls back to the analytic segmentation."""
        obs = as_observation(obs)
        if self.models.segmentation is None or obs.xyz_image is None:
            return self.rules.segment(obs)
        t0 = time.perf_counter()
        pts = np.asarray(obs.points, dtype=float)
        xyz = np.asarray(obs.xyz_image)
        valid = np.isfinite(xyz).all(axis=-1)
        cloud_pixel = obs.cloud_pixel
        seg = self.segment_image(xyz, valid, pixels=cloud_pixel)
        lab = seg["pixel_instance"].astype(np.int64) if cloud_pixel is not None else self._match_low(pts, seg)
        # ids 0.. by decreasing size (ties: first point), TABLE where no instance
        ids, first, counts = np.unique(lab[lab > 0], return_index=True, return_counts=True)
        order = np.lexsort((first, -counts))
        remap = np.zeros(int(lab.max()) + 1 if len(lab) else 1, dtype=np.int64) + TABLE
        remap[ids[order]] = np.arange(len(ids))
        labels = remap[lab]
        scfg = self.cfg.proposals.segmentation
        _, n, c = table_mask(pts, scfg.table_distance, scfg.table_fit_window)
        instances = tuple(Instance(int(i), pts[labels == i].mean(axis=0), np.flatnonzero(labels == i)) for i in range(len(ids)))
        self.last_segment_timings_ms = {**seg["timings_ms"], "total": _ms(t0)}
        return Segmentation(instances, labels, n, float(c), "learned")

    def _match_low(self, pts: np.ndarray, seg: dict) -> np.ndarray:
        """Per point, the instance (1..K, 0 none) of the nearest labelled low-resolution pixel within ``match_dist_m``."""
        low = seg["instance_map_low"]
        m = low >= 0
        if not m.any():
            return np.zeros(len(pts), dtype=np.int64)
        d, i = cKDTree(seg["xyz_low"][m]).query(pts, k=1)
        return np.where(d <= self.match_dist_m, low[m][i], 0).astype(np.int64)

    def _instances_of(self, labels: np.ndarray, pts: np.ndarray, point_idx: np.ndarray, at: np.ndarray) -> np.ndarray:
        """Instance of each proposal: its proposing point's, else the nearest instance point to ``at``
        (its TCP origin) within ``instance_reach_m``; -1 when none."""
        inst = labels[point_idx].astype(np.int64) if len(point_idx) else np.zeros(0, dtype=np.int64)
        off = np.flatnonzero(inst < 0)
        on = np.flatnonzero(labels >= 0)
        if len(off) and len(on):
            d, j = cKDTree(pts[on]).query(at[off], k=1, distance_upper_bound=self.instance_reach_m)
            found = np.isfinite(d)
            inst[off[found]] = labels[on[j[found]]]
        return inst

    def score(self, observation, reachable: Reachable | None = None, rng: np.random.Generator | None = None,
              segmentation: Segmentation | None = None) -> Proposals:
        """:class:`~perception.scorer.Proposals` of an observation (an Observation, a ``Capture`` or an
        (N, 3) cloud): the network's grasps and suctions on the instances of ``segmentation`` (default:
        :meth:`segment`'s), best first, and, with ``reachable``, the rule-based pushes. Proposals off
        every instance are dropped (the executive picks instances). ``rng`` is not used (the network is
        deterministic); it is accepted for the Scorer interface."""
        obs = as_observation(observation)
        pts = np.asarray(obs.points, dtype=float)
        times: dict[str, float] = {}
        t0 = time.perf_counter()
        seg = segmentation if segmentation is not None else self.segment(obs)
        times["segmentation"] = _ms(t0)
        kinds = set(self.rules.tools.values())
        grasps, suctions = GraspProposals.empty(), SuctionProposals.empty()
        point_suction = np.zeros(len(pts))
        if self.models.prehensile is not None and len(pts):
            t = time.perf_counter()
            inf = self.inference
            pre = self.prehensile(pts, inf.collision_pool if inf.collision_check else 1)
            times.update(pre["timings_ms"])
            times["prehensile"] = _ms(t)
            if "gripper" in kinds:
                T, w = pre["grasp_poses"], np.clip(pre["grasp_widths"], 0.0, self.rules.gripper.max_opening)
                inst = self._instances_of(seg.labels, pts, pre["grasp_points"], T[:, :3, 3])
                keep = np.flatnonzero(inst >= 0)
                if inf.collision_check:
                    t = time.perf_counter()
                    keep = keep[self._hands_free(T[keep], w[keep], inst[keep], pts, seg)]
                    times["grasp_collision"] = _ms(t)
                keep = keep[:inf.max_grasps]
                T, w, inst = T[keep], w[keep], inst[keep]
                margin = self.cfg.proposals.grasp.width_margin
                contact_w = np.maximum(w - 2.0 * margin, 0.0)
                y = T[:, :3, 1]
                contacts = np.stack([T[:, :3, 3] - 0.5 * contact_w[:, None] * y, T[:, :3, 3] + 0.5 * contact_w[:, None] * y], axis=1)
                grasps = GraspProposals(T, w, contact_w, pre["grasp_scores"][keep], inst, contacts)
            if "suction" in kinds:
                T = pre["suction_poses"]
                inst = self._instances_of(seg.labels, pts, pre["suction_points"], T[:, :3, 3])
                keep = np.flatnonzero(inst >= 0)
                if inf.seal_check and len(keep):
                    t = time.perf_counter()
                    keep = keep[self._seal_possible(T[keep], inst[keep], pts, seg, obs)]
                    times["suction_seal"] = _ms(t)
                suctions = SuctionProposals(T[keep], pre["suction_scores"][keep], inst[keep], pre["suction_points"][keep])
                # the analytic scorer's lever rule (a far-off cup peels a heavy object off)
                suctions = within_lever(suctions, seg, self.cfg.proposals.suction.max_lever)
                point_suction = np.where(seg.labels >= 0, pre["point_suction"], 0.0)
        times["total"] = _ms(t0)
        pushes = self.rules.deferred_pushes(obs, seg, grasps, suctions, reachable, times)
        return Proposals(grasps, suctions, seg, pushes, point_suction, np.zeros((0, 3)), times, "learned")

    def _seal_possible(self, T: np.ndarray, inst: np.ndarray, pts: np.ndarray, seg: Segmentation, obs) -> np.ndarray:
        """(S,) bool: the suctions whose cup (TCP at the cup face, z its axis) sits on a complete,
        flat ring of their own instance in the observed image (or cloud), by the analytic seal
        test's rules (:func:`perception.suction_proposals.seal_scores` > 0)."""
        scfg = self.cfg.proposals.suction
        proj = ring_projector(pts, np.asarray(seg.labels, np.int64), cKDTree(pts), scfg, obs.xyz_image, obs.K,
                              obs.T_world_camera, seg.dense_points, seg.dense_labels)
        seal = seal_scores(proj, T[:, :3, 3], T[:, :3, 2], inst, self.rules.suction.cup_radius, scfg)
        return seal.score > 0.0

    def _hands_free(self, T: np.ndarray, w: np.ndarray, inst: np.ndarray, pts: np.ndarray, seg: Segmentation) -> np.ndarray:
        """(G,) bool: the grasps whose hand clears the observed objects and the table, tested as the
        analytic proposals are (:func:`perception.grasp_proposals.whole_hand_free`), on the
        segmentation's object voxels (or the cloud off the table) with their instance labels."""
        gcfg = self.cfg.proposals.grasp
        if seg.dense_points is not None:
            obj, lab = np.asarray(seg.dense_points, float), np.asarray(seg.dense_labels, np.int64)
        else:
            off = seg.labels != TABLE
            obj, lab = pts[off], np.asarray(seg.labels, np.int64)[off]
        obj, lab, _ = voxel_downsample(obj, gcfg.collision_voxel, lab)
        return whole_hand_free(T, w, obj, seg.table_normal, seg.table_offset, gcfg, self.rules.gripper, lab, inst)


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1000.0
