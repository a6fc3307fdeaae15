"""CPU inference time of both PGS models on one scene (issue 8's target: at most 0.5 s on the 2-core CPU).

What is timed is what ``pgs clear --scorer learned`` runs per perception: ``LearnedScorer.score``
without pushes (no reach test) on one 16,384-point observation: the U-Net on the XYZ image
subsampled by the configured stride (4: 258 x 193, padded to 272 x 208), mean shift, the labels at the
cloud's pixels and the table plane (``segment``), then the geometry plan (fpsample FPS + cKDTree ball
queries), the PointNet++ grasp + suction network, decoding + pose NMS and the instance of each
proposal. Also timed: ``LearnedScorer.predict`` (the same networks, plus the full-resolution instance
map).

Scene: ``--scene FILE.npz``, a sample of a data set built by ``pgs dataset`` (its ``.truth`` beside
it gives the camera), or by default a synthetic one (perception.pgsnet.synthetic: boxes and cylinders
on the shipped table). Weights: ``--model DIR`` (default: the shipped weights,
perception/pgsnet/weights), or ``--random`` (freshly initialized, default architecture; nothing
passes the positivity threshold, so that run uses threshold 0: every point is a candidate, the most
decoding work the scorer ever does).

Run: ``PYTHONPATH=. python benchmarks/pgsnet_inference.py [--scene runs/data/test/scene_00002.npz]
[--repeats 20] [--threads 1 2]``; writes benchmarks/results/pgsnet_inference.json with one entry per
torch thread count. The machine is shared with other developers: each run records the load average
before and after, and its median is the figure to quote.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch

from executive.config import load_config
from perception.observation import Observation
from perception.pgsnet import synthetic
from perception.pgsnet.prehensile import count_parameters
from perception.pgsnet.scorer import SHIPPED_WEIGHTS, LearnedScorer, LoadedModels, load_models
from perception.pgsnet.train import build_model

RESULTS = Path(__file__).parent / "results" / "pgsnet_inference.json"


def state_dict_mb(model: torch.nn.Module) -> float:
    buf = io.BytesIO()
    torch.save(model.state_dict(), buf)
    return buf.tell() / 1e6


def load_scene(path: Path | None, objects: int, seed: int, num_points: int) -> tuple[Observation, dict, str]:
    """(observation, predict's capture dict, description) of a data-set sample or a synthetic scene."""
    if path is not None:
        from perception.pgsnet.builder import read_truth, truth_path
        from perception.pgsnet.dataset import read_sample
        from perception.pgsnet.evaluate import observation_from_sample

        arrays = read_sample(path)
        obs = observation_from_sample(arrays, read_truth(truth_path(path)))
        desc = f"data-set sample {path}"
    else:
        rng = np.random.default_rng(seed)
        sc = synthetic.render(synthetic.random_objects(objects, rng), rng, num_points=num_points)
        xyz = np.where(sc.valid[..., None], sc.xyz_world, np.nan)
        obs = Observation(points=np.asarray(sc.cloud, dtype=np.float64), viewpoint=np.asarray(synthetic.SynthCamera().position, dtype=float),
                          xyz_image=xyz, cloud_pixel=np.asarray(sc.cloud_pixel, dtype=np.int64))
        desc = f"synthetic scene ({objects} objects, seed {seed})"
    capture = {"cloud": obs.points.astype(np.float32), "xyz_world": obs.xyz_image,
               "valid": np.isfinite(obs.xyz_image).all(axis=-1), "cloud_pixel": obs.cloud_pixel}
    return obs, capture, desc


def _time(fn, repeats: int) -> tuple[np.ndarray, list]:
    for _ in range(3):  # warm-up (allocator, oneDNN primitives)
        fn()
    totals, parts = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        parts.append(fn())
        totals.append(time.perf_counter() - t)
    return np.array(totals), parts


def _stats(totals: np.ndarray) -> dict:
    return {"median_total_s": round(float(np.median(totals)), 4), "p90_total_s": round(float(np.percentile(totals, 90)), 4),
            "min_total_s": round(float(np.min(totals)), 4)}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None, help="directory with prehensile.pt and segmentation.pt (default: the shipped weights)")
    ap.add_argument("--random", action="store_true", help="freshly initialized weights of the default architecture (threshold 0)")
    ap.add_argument("--scene", type=Path, default=None, help="a data-set sample .npz (default: a synthetic scene)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="torch thread counts to time, in turn")
    ap.add_argument("--objects", type=int, default=14)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)

    torch.manual_seed(args.seed)
    cfg = load_config()
    if args.random:
        ncfg = cfg.network
        models = LoadedModels(build_model("prehensile", ncfg).eval(), build_model("segmentation", ncfg).eval(), ncfg, ncfg)
        weights = "random initialization (default architecture)"
        inference = dataclasses.replace(cfg.network.inference, grasp_threshold=0.0, suction_threshold=0.0, num_threads=0)
    else:
        model_dir = args.model or SHIPPED_WEIGHTS
        models = load_models(model_dir)
        weights = str(model_dir if args.model else "shipped weights (perception/pgsnet/weights)")
        inference = dataclasses.replace(cfg.network.inference, num_threads=0)  # set per run below
    scorer = LearnedScorer(models, inference, cfg=cfg)
    obs, capture, scene_desc = load_scene(args.scene, args.objects, args.seed, models.prehensile_cfg.prehensile.num_points)

    def run_score():
        p = scorer.score(obs)
        return {**scorer.last_segment_timings_ms, **{k: v for k, v in p.timings_ms.items() if k != "total"},
                "_counts": (len(p.grasps), len(p.suctions), len(p.segmentation.instances))}

    def run_predict():
        return scorer.predict(capture).timings_ms

    runs = {}
    counts = None
    for threads in args.threads:
        torch.set_num_threads(threads)
        load_before = os.getloadavg()
        s_tot, s_parts = _time(run_score, args.repeats)
        p_tot, p_parts = _time(run_predict, max(3, args.repeats // 2))
        load_after = os.getloadavg()
        counts = s_parts[-1].pop("_counts")
        for p in s_parts:
            p.pop("_counts", None)
        runs[str(threads)] = {
            "score": {**_stats(s_tot), "median_parts_ms": {k: round(float(np.median([p[k] for p in s_parts])), 2) for k in s_parts[0]}},
            "predict": {**_stats(p_tot), "median_parts_ms": {k: round(float(np.median([p[k] for p in p_parts])), 2) for k in p_parts[0]}},
            "loadavg_before": [round(v, 2) for v in load_before], "loadavg_after": [round(v, 2) for v in load_after],
        }
    seg_cfg = models.segmentation_cfg.segmentation
    h, w = obs.xyz_image.shape[:2]
    result = {
        "target_s": 0.5,
        "default_threads": cfg.network.inference.num_threads,
        "runs_by_torch_threads": runs,
        "repeats": args.repeats,
        "scene": scene_desc,
        "cloud_points": int(len(obs.points)),
        "image": [w, h],
        "unet_input": [(w + seg_cfg.input_stride - 1) // seg_cfg.input_stride, (h + seg_cfg.input_stride - 1) // seg_cfg.input_stride],
        "sa_npoints": list(models.prehensile_cfg.prehensile.sa_npoints),
        "proposals_of_score": {"grasps": int(counts[0]), "suctions": int(counts[1]), "instances": int(counts[2])},
        "weights": weights,
        "thresholds": {"grasp": inference.grasp_threshold, "suction": inference.suction_threshold},
        "parameters": {"prehensile": count_parameters(models.prehensile), "segmentation": count_parameters(models.segmentation)},
        "weights_mb": {"prehensile": round(state_dict_mb(models.prehensile), 2),
                       "segmentation": round(state_dict_mb(models.segmentation), 2)},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "torch": torch.__version__,
                    "note": ("2 cores shared with other developers' jobs (see each run's load average); with the "
                             "cores oversubscribed, 2 torch threads spin against each other and can run slower than 1")},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("runs_by_torch_threads", "proposals_of_score", "scene")}, indent=2))
    return result


if __name__ == "__main__":
    main()
