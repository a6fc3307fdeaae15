"""CPU inference time of both PGS models on one scene (issue 8's target: at most 0.5 s on the 2-core CPU).

One synthetic scene (perception.pgsnet.synthetic: boxes and cylinders on the shipped 0.36 x 1.20 m
table, the overhead camera's 1032 x 772 XYZ image, a 16,384-point cloud) goes through
``LearnedScorer.predict``: geometry plan (fpsample FPS + cKDTree ball queries), the PointNet++ grasp +
suction network, decoding + pose NMS, the U-Net on the XYZ image subsampled by the configured stride
(4: 258 x 193, padded to 272 x 208), mean shift, and the label transfer back to 1032 x 772 and to
the cloud.

Weights: ``--model DIR`` (trained files) or, by default, freshly initialized ones with the
default architecture; ``--segmentation-model DIR`` swaps in a trained U-Net (the committed figures
use the one ``benchmarks/pgsnet_synthetic_segmentation.py --keep DIR`` trains: a random U-Net labels
pixels at random, which makes mean shift and the label transfer far slower than a trained one). Random weights propose nothing above the 0.5 positivity threshold, so the
timed run uses threshold 0 for grasps and suctions: every point is a candidate, the best 4,096 by
score are decoded and NMS-thinned (the most decoding work the scorer ever does).

Run: ``PYTHONPATH=. python benchmarks/pgsnet_inference.py [--repeats 20] [--threads 1 2]``; writes
benchmarks/results/pgsnet_inference.json with one entry per torch thread count. The machine is shared
with other developers: each run records the load average before and after, and its median is the
figure to quote.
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
from perception.pgsnet import synthetic
from perception.pgsnet.prehensile import count_parameters
from perception.pgsnet.scorer import LearnedScorer, LoadedModels, load_models
from perception.pgsnet.train import build_model

RESULTS = Path(__file__).parent / "results" / "pgsnet_inference.json"


def state_dict_mb(model: torch.nn.Module) -> float:
    buf = io.BytesIO()
    torch.save(model.state_dict(), buf)
    return buf.tell() / 1e6


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None, help="directory with prehensile.pt and segmentation.pt")
    ap.add_argument("--segmentation-model", type=Path, default=None,
                    help="directory with a segmentation.pt to use instead (e.g. from pgsnet_synthetic_segmentation.py --keep)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="torch thread counts to time, in turn")
    ap.add_argument("--objects", type=int, default=14)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)

    torch.manual_seed(args.seed)
    ncfg = load_config().network
    if args.model is not None:
        models = load_models(args.model)
        weights = str(args.model)
    else:
        models = LoadedModels(build_model("prehensile", ncfg).eval(), build_model("segmentation", ncfg).eval(), ncfg, ncfg)
        weights = "random initialization (default architecture)"
    if args.segmentation_model is not None:
        seg = load_models(args.segmentation_model, require=("segmentation",))
        models.segmentation, models.segmentation_cfg = seg.segmentation, seg.segmentation_cfg
        weights += f"; segmentation: {args.segmentation_model} ({seg.info['segmentation'].get('iterations')} iterations on synthetic scenes)"
    inference = dataclasses.replace(models.prehensile_cfg.inference, grasp_threshold=0.0, suction_threshold=0.0,
                                    num_threads=0)  # set per run below
    scorer = LearnedScorer(models, inference)

    rng = np.random.default_rng(args.seed)
    t = time.perf_counter()
    scene = synthetic.render(synthetic.random_objects(args.objects, rng), rng, num_points=models.prehensile_cfg.prehensile.num_points)
    render_s = time.perf_counter() - t
    capture = {"cloud": scene.cloud, "xyz_world": scene.xyz_world, "valid": scene.valid, "cloud_pixel": scene.cloud_pixel}

    runs = {}
    for threads in args.threads:
        torch.set_num_threads(threads)
        load_before = os.getloadavg()
        for _ in range(3):  # warm-up (allocator, oneDNN primitives)
            scorer.predict(capture)
        totals, parts = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            props = scorer.predict(capture)
            totals.append(time.perf_counter() - t)
            parts.append(props.timings_ms)
        load_after = os.getloadavg()
        totals_ms = np.array(totals) * 1e3
        part_ms = {k: round(float(np.median([p[k] for p in parts])), 2) for k in parts[0]}
        runs[str(threads)] = {
            "median_total_s": round(float(np.median(totals_ms) / 1e3), 4),
            "p90_total_s": round(float(np.percentile(totals_ms, 90) / 1e3), 4),
            "min_total_s": round(float(np.min(totals_ms) / 1e3), 4),
            "median_parts_ms": part_ms,
            "loadavg_before": [round(v, 2) for v in load_before], "loadavg_after": [round(v, 2) for v in load_after],
        }
    seg_cfg = models.segmentation_cfg.segmentation
    h, w = scene.xyz_world.shape[:2]
    result = {
        "target_s": 0.5,
        "default_threads": ncfg.inference.num_threads,
        "runs_by_torch_threads": runs,
        "repeats": args.repeats,
        "cloud_points": int(len(scene.cloud)),
        "image": [w, h],
        "unet_input": [(w + seg_cfg.input_stride - 1) // seg_cfg.input_stride, (h + seg_cfg.input_stride - 1) // seg_cfg.input_stride],
        "unet_input_stride": seg_cfg.input_stride,
        "proposals": {"grasps": int(len(props.grasp_poses)), "suctions": int(len(props.suction_poses)),
                      "instances": int(len(props.instances))},
        "weights": weights,
        "thresholds": "0 (worst-case decoding; see the docstring)",
        "parameters": {"prehensile": count_parameters(models.prehensile), "segmentation": count_parameters(models.segmentation)},
        "weights_mb": {"prehensile": round(state_dict_mb(models.prehensile), 2),
                       "segmentation": round(state_dict_mb(models.segmentation), 2)},
        "scene": {"objects": args.objects, "seed": args.seed, "render_s": round(render_s, 2)},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "torch": torch.__version__,
                    "note": ("2 cores shared with other developers' jobs (see each run's load average); with the "
                             "cores oversubscribed, 2 torch threads spin against each other and run several "
                             "times slower than 1")},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("runs_by_torch_threads", "proposals")}, indent=2))
    return result


if __name__ == "__main__":
    main()
