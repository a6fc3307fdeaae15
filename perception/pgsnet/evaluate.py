"""``pgs eval``: the learned PGS models against the analytic baselines on a data set's test split.

Per test scene (a sample of ``pgs dataset`` and its ``.truth`` file), on the same noisy capture:

- grasps: the network's (``LearnedScorer.prehensile``: positivity >= threshold, NMS, ranked by
  positivity x predicted quality) vs the antipodal :class:`~perception.scorer.AnalyticScorer`'s;
  each grasp's minimum friction from the meshes (:class:`.ground_truth.MeshJudge`), then
  GraspNet-1Billion's AP / AP0.8 / AP0.4 (precision@k, k = 1..top_k, over mu = 0.2..1.2);
- suctions: the network's vs the analytic seal score and the Normal-STD baseline; each suction's
  quality (seal x wrench) from the meshes, then SuctionNet-1Billion's AP (thresholds 0.2..0.8);
- instance segmentation: the U-Net + mean shift vs ``depth_edges`` and ``euclidean`` on the cloud
  points, UOIS overlap P / R / F against the simulator's masks;
- the network's proposals as the executive gets them (``LearnedScorer.score``: only those on an
  instance of its segmentation, widths within the gripper, grasps whose whole hand clears the
  observed cloud and the table as the analytic grasps' does (``network.inference.collision_check``),
  suctions within the analytic scorer's ``proposals.suction.max_lever`` of their instance's
  centroid), the row "executive path";
- for reference, the data set's own labels (the mesh-label positives ranked by their label score)
  through the same checks: what a perfect copy of the training targets would reach.

The figures are on our synthetic data (simulated library scenes, simulated sensor noise), not on the
paper's real scenes; they compare methods, they do not reproduce the paper's numbers.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from executive.config import PgsConfig, to_dict

from .builder import DatasetError, read_manifest, read_truth, split_samples, truth_path
from .dataset import read_sample
from .ground_truth import MeshJudge
from .metrics import (grasp_ap_table, overlap_prf, summarize_grasp_tables, summarize_overlap, summarize_suction_tables,
                      suction_ap_table)

NOTE = ("figures on our synthetic data: simulated library scenes with simulated sensor noise (pgs dataset), "
        "not the paper's real scenes; they compare the methods here, they do not reproduce the paper's numbers")
GRASP_METHODS = ("learned", "learned_executive", "antipodal", "labels")
SUCTION_METHODS = ("learned", "learned_executive", "seal", "normal_std", "labels")
SEGMENTATION_METHODS = ("learned", "depth_edges", "euclidean")
LABELS = {"learned": "PGS network (learned)", "learned_executive": "PGS net., executive path", "antipodal": "antipodal (analytic)", "seal": "seal score (analytic)",
          "normal_std": "Normal-STD (analytic)", "depth_edges": "depth_edges (analytic)",
          "euclidean": "euclidean clustering", "labels": "mesh labels (reference)"}


def observation_from_sample(arrays: dict, truth):
    """The :class:`~perception.observation.Observation` of a stored scene (noisy image and cloud, camera,
    the simulator's ids per point)."""
    from perception.observation import Observation

    valid = np.asarray(arrays["valid"], dtype=bool)
    xyz = np.where(valid[..., None], arrays["xyz_image"].astype(np.float64), np.nan)
    T = np.asarray(truth.T_world_camera, dtype=float)
    depth = np.where(valid, np.nan_to_num((np.nan_to_num(xyz) - T[:3, 3]) @ T[:3, 2]), 0.0).astype(np.float32)
    pix = np.asarray(arrays["cloud_pixel"], dtype=np.int64)
    return Observation(points=arrays["points"].astype(np.float64), viewpoint=T[:3, 3].copy(),
                       point_seg=point_ids(arrays), depth=depth, K=np.asarray(truth.K, float), T_world_camera=T,
                       xyz_image=xyz, cloud_pixel=pix)


def point_ids(arrays: dict) -> np.ndarray:
    """(N,) the simulator's id of each cloud point (0 background, 1 table, 2.. objects)."""
    pix = np.asarray(arrays["cloud_pixel"], dtype=np.int64)
    inst = arrays["instance"][pix[:, 0], pix[:, 1]]
    fg = arrays["fg_label"][pix[:, 0], pix[:, 1]]
    return np.where(inst > 0, inst + 1, np.where(fg == 1, 1, 0)).astype(np.int64)


def _label_predictions(arrays: dict, coding_symmetric: bool = True):
    """The stored positives as predictions: grasp (T, width, score), suction (T, score)."""
    from .bins import pose_from_params

    g = np.flatnonzero(arrays["grasp_positive"])
    s = np.flatnonzero(arrays["suction_positive"])
    Tg = pose_from_params(arrays["grasp_center"][g].astype(float), arrays["grasp_angles"][g].astype(float))
    Ts = pose_from_params(arrays["points"][s].astype(float), arrays["suction_angles"][s].astype(float))
    return (Tg, arrays["grasp_width"][g].astype(float), arrays["grasp_score"][g].astype(float)), \
        (Ts, arrays["suction_score"][s].astype(float))


def evaluate(cfg: PgsConfig, data_dir: str | Path, model_dir: str | Path | None = None, split: str = "test",
             max_scenes: int | None = None, progress: bool = True, device: str | None = None) -> dict:
    """Evaluate on ``data_dir``'s ``split``; returns the ``metrics.json`` document (see the module doc)."""
    from perception.scorer import AnalyticScorer

    from .scorer import SHIPPED_WEIGHTS, LearnedScorer

    data_dir = Path(data_dir)
    manifest = read_manifest(data_dir)
    if manifest is None:
        raise DatasetError(f"{data_dir}: no manifest.json (evaluate a data set built by pgs dataset)")
    files = split_samples(data_dir, split)
    if max_scenes is not None:
        files = files[:max_scenes]
    if not files:
        raise DatasetError(f"{data_dir}: no scenes in its {split} split (build more scenes)")
    missing = [f for f in files if not truth_path(f).exists()]
    if missing:
        raise DatasetError(f"{missing[0]}: no {truth_path(missing[0]).name} beside it (rebuild the scene with pgs dataset)")
    model_dir = Path(model_dir) if model_dir is not None else SHIPPED_WEIGHTS
    learned = LearnedScorer.load(cfg, model_dir, device)
    analytic = AnalyticScorer(cfg)  # depth_edges, seal
    normal_std = AnalyticScorer(cfg, suction_method="normal_std")
    euclid = AnalyticScorer(cfg, segmentation="euclidean")
    top_k = cfg.network.eval.top_k
    g_tabs = {m: [] for m in GRASP_METHODS}
    s_tabs = {m: [] for m in SUCTION_METHODS}
    s_seal = {m: [] for m in SUCTION_METHODS}  # the seal score alone as the quality (no wrench term)
    seg_res = {m: [] for m in SEGMENTATION_METHODS}
    times = {"learned_segment": [], "learned_prehensile": [], "learned_total": [], "analytic_total": []}
    per_scene = []
    from tqdm import tqdm

    for path in tqdm(files, desc="pgs eval", unit="scene", disable=not progress, dynamic_ncols=True):
        arrays = read_sample(path)
        truth = read_truth(truth_path(path))
        obs = observation_from_sample(arrays, truth)
        judge = MeshJudge(cfg, truth.meshes, truth.porous, truth.mass, truth.com, np.random.default_rng(truth.seed))
        gt = np.where(obs.point_seg >= 2, obs.point_seg - 1, 0)
        row: dict = {"file": str(path.relative_to(data_dir)), "seed": truth.seed, "objects": len(truth.meshes)}
        # learned
        t0 = time.perf_counter()
        seg_l = learned.segment(obs)
        t1 = time.perf_counter()
        pre = learned.prehensile(obs.points)
        t2 = time.perf_counter()
        times["learned_segment"].append(t1 - t0)
        times["learned_prehensile"].append(t2 - t1)
        times["learned_total"].append(t2 - t0)
        preds_g = {"learned": (pre["grasp_poses"], pre["grasp_widths"], pre["grasp_scores"])}
        preds_s = {"learned": (pre["suction_poses"], pre["suction_scores"])}
        # what the executive gets (LearnedScorer.score): proposals on the instances only, widths within
        # the gripper, suctions within the analytic scorer's lever rule
        pe = learned.score(obs, segmentation=seg_l)
        preds_g["learned_executive"] = (pe.grasps.T_world_tcp, pe.grasps.width, pe.grasps.score)
        preds_s["learned_executive"] = (pe.suctions.T_world_tcp, pe.suctions.score)
        # analytic
        rng = np.random.default_rng(truth.seed)
        t0 = time.perf_counter()
        pa = analytic.score(obs, rng=rng)
        times["analytic_total"].append(time.perf_counter() - t0)
        preds_g["antipodal"] = (pa.grasps.T_world_tcp, pa.grasps.width, pa.grasps.score)
        preds_s["seal"] = (pa.suctions.T_world_tcp, pa.suctions.score)
        pn = normal_std.score(obs, rng=np.random.default_rng(truth.seed), segmentation=pa.segmentation)
        preds_s["normal_std"] = (pn.suctions.T_world_tcp, pn.suctions.score)
        lg, ls = _label_predictions(arrays)
        preds_g["labels"], preds_s["labels"] = lg, ls
        for m in GRASP_METHODS:
            T, w, conf = preds_g[m]
            mf = judge.grasp_min_friction(T, w)
            g_tabs[m].append(grasp_ap_table(conf, mf, top_k=top_k))
            row[f"grasp_{m}"] = {"n": int(len(conf)), **summarize_grasp_tables([g_tabs[m][-1]])}
        for m in SUCTION_METHODS:
            T, conf = preds_s[m]
            q = judge.suction_quality(T)
            s_tabs[m].append(suction_ap_table(conf, q, top_k=top_k))
            s_seal[m].append(suction_ap_table(conf, judge.suction_quality(T, wrench=False), top_k=top_k))
            row[f"suction_{m}"] = {"n": int(len(conf)), **summarize_suction_tables([s_tabs[m][-1]]),
                                   "AP_seal_only": summarize_suction_tables([s_seal[m][-1]])["AP"]}
        segs = {"learned": seg_l, "depth_edges": pa.segmentation, "euclidean": euclid.segment(obs)}
        for m in SEGMENTATION_METHODS:
            pred = np.where(segs[m].labels >= 0, segs[m].labels + 1, 0)
            r = overlap_prf(pred, gt)
            seg_res[m].append(r)
            row[f"segmentation_{m}"] = {k: r[k] for k in ("P", "R", "F", "detected", "gt")}
        per_scene.append(row)
    t_learned = np.asarray(times["learned_total"])
    result = {
        "note": NOTE,
        "data": {"dir": str(data_dir), "split": split, "scenes": len(files), "seed": manifest.get("seed"),
                 "generator_version": manifest.get("generator_version"), "config_hash": manifest.get("config_hash"),
                 "objects": manifest.get("dataset", {}).get("objects")},
        "model": {"dir": "perception/pgsnet/weights" if model_dir.resolve() == SHIPPED_WEIGHTS.resolve() else str(model_dir),
                  "shipped": model_dir.resolve() == SHIPPED_WEIGHTS.resolve(),
                  "info": {k: {kk: v for kk, v in i.items() if kk != "val"} for k, i in learned.models.info.items()}},
        "grasp": {m: summarize_grasp_tables(g_tabs[m]) for m in GRASP_METHODS},
        "suction": {m: {**summarize_suction_tables(s_tabs[m]), "AP_seal_only": summarize_suction_tables(s_seal[m])["AP"]}
                    for m in SUCTION_METHODS},
        "segmentation": {m: summarize_overlap(seg_res[m]) for m in SEGMENTATION_METHODS},
        "timing_s": {k: {"median": round(float(np.median(v)), 4), "max": round(float(np.max(v)), 4)} for k, v in times.items()},
        "settings": {"top_k": top_k, "eval": to_dict(cfg.network.eval), "inference": to_dict(learned.inference),
                     "torch_threads": _torch_threads()},
        "machine": {"cpus": os.cpu_count(), "load_avg": [round(v, 2) for v in os.getloadavg()]},
        "per_scene": per_scene,
    }
    g, s, sg = result["grasp"], result["suction"], result["segmentation"]
    result["targets"] = {
        "grasp_AP_above_antipodal": bool(g["learned"]["AP"] > g["antipodal"]["AP"]),
        "suction_AP_above_seal_and_normal_std": bool(s["learned"]["AP"] > max(s["seal"]["AP"], s["normal_std"]["AP"])),
        "grasp_AP_executive_path_above_antipodal": bool(g["learned_executive"]["AP"] > g["antipodal"]["AP"]),
        "suction_AP_executive_path_above_seal_and_normal_std": bool(
            s["learned_executive"]["AP"] > max(s["seal"]["AP"], s["normal_std"]["AP"])),
        "segmentation_F_at_least_0.90": bool(sg["learned"]["F"] >= 0.90),
        "inference_median_at_most_0.5_s": bool(np.median(t_learned) <= 0.5),
    }
    return result


def _torch_threads() -> int:
    import torch

    return int(torch.get_num_threads())


def format_table(result: dict) -> str:
    """The one comparison table of ``pgs eval`` (scores x 100, as the papers print them)."""
    def f(v):
        return f"{100 * v:6.1f}" if v is not None and np.isfinite(v) else "     -"

    rows = []
    g, s, sg = result["grasp"], result["suction"], result["segmentation"]
    order = ["learned", "learned_executive", "antipodal", "seal", "normal_std", "depth_edges", "euclidean", "labels"]
    for m in order:
        ga = g.get(m, {})
        sa = s.get(m, {})
        se = sg.get(m, {})
        rows.append(f"{LABELS[m]:<26} {f(ga.get('AP'))} {f(ga.get('AP0.8'))} {f(ga.get('AP0.4'))} | {f(sa.get('AP'))} "
                    f"{f(sa.get('AP_seal_only'))} | "
                    f"{f(se.get('P'))} {f(se.get('R'))} {f(se.get('F'))}")
    d = result["data"]
    t = result["timing_s"]["learned_total"]
    head = (f"PGS evaluation: {d['scenes']} {d['split']} scenes of {d['dir']} (seed {d['seed']}, {d['objects'][0]}-{d['objects'][1]} "
            f"objects)\n{'method':<26} {'grasp AP':>6} {'AP0.8':>6} {'AP0.4':>6} | {'suct.AP':>6} {'(seal)':>6} | "
            f"{'seg P':>6} {'R':>6} {'F':>6}")
    foot = ("suction AP: quality = seal x wrench on the meshes; (seal): the seal score alone. Scores x 100.\n"
            f"learned inference (U-Net + mean shift + PointNet++ + decoding) per scene: median {t['median']:.2f} s, "
            f"max {t['max']:.2f} s ({result['settings']['torch_threads']} torch thread(s), load average "
            f"{result['machine']['load_avg'][0]:.1f} on {result['machine']['cpus']} CPUs)\nNOTE: {NOTE}")
    return "\n".join([head, "-" * 89, *rows, "-" * 89, foot])


def write_metrics(result: dict, out_dir: str | Path) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "metrics.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    (out / "table.txt").write_text(format_table(result) + "\n")
    return path
