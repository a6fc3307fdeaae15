"""CPU inference time of both PGS models on one scene (issue 8's target: at most 0.5 s on the 2-core CPU).

One synthetic scene (perception.pgsnet.synthetic: boxes and cylinders on the shipped 0.36 x 1.20 m
table, the overhead camera's 1032 x 772 XYZ image, a 16,384-point cloud) goes through
``LearnedScorer.score``: geometry plan (fpsample FPS + cKDTree ball queries), the PointNet++ grasp +
suction network, decoding + pose NMS, the U-Net on the XYZ image subsampled by the configured stride
(4: 258 x 193, padded to 272 x 208), mean shift, and the label transfer back to 1032 x 772 and to
the cloud.

Weights: ``--model DIR`` (trained files) or, by default, freshly initialized ones with the
default architecture. Random weights propose nothing above the 0.5 positivity threshold, so the
timed run uses threshold 0 for grasps and suctions: every point is a candidate, the best 4,096 by
score are decoded and NMS-thinned (the most decoding work the scorer ever does). The random U-Net
labels an arbitrary share of the pixels as objects, and mean shift clusters all of them.

Run: ``PYTHONPATH=. python benchmarks/pgsnet_inference.py [--repeats 20] [--threads 2]``; writes
benchmarks/results/pgsnet_inference.json. The machine is shared with other developers: the load
average before and after is recorded, and the median is the figure to quote.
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
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--objects", type=int, default=14)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    ncfg = load_config().network
    if args.model is not None:
        models = load_models(args.model)
        weights = str(args.model)
    else:
        models = LoadedModels(build_model("prehensile", ncfg).eval(), build_model("segmentation", ncfg).eval(), ncfg, ncfg)
        weights = "random initialization (default architecture)"
    inference = dataclasses.replace(models.prehensile_cfg.inference, grasp_threshold=0.0, suction_threshold=0.0,
                                    num_threads=args.threads)
    scorer = LearnedScorer(models, inference)

    rng = np.random.default_rng(args.seed)
    t = time.perf_counter()
    scene = synthetic.render(synthetic.random_objects(args.objects, rng), rng, num_points=models.prehensile_cfg.prehensile.num_points)
    render_s = time.perf_counter() - t
    capture = {"cloud": scene.cloud, "xyz_world": scene.xyz_world, "valid": scene.valid, "cloud_pixel": scene.cloud_pixel}

    load_before = os.getloadavg()
    for _ in range(3):  # warm-up (allocator, oneDNN primitives)
        scorer.score(capture)
    totals, parts = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        props = scorer.score(capture)
        totals.append(time.perf_counter() - t)
        parts.append(props.timings_ms)
    load_after = os.getloadavg()
    totals_ms = np.array(totals) * 1e3
    part_ms = {k: float(np.median([p[k] for p in parts])) for k in parts[0]}
    seg_cfg = models.segmentation_cfg.segmentation
    h, w = scene.xyz_world.shape[:2]
    result = {
        "target_s": 0.5,
        "median_total_s": float(np.median(totals_ms) / 1e3),
        "p90_total_s": float(np.percentile(totals_ms, 90) / 1e3),
        "min_total_s": float(np.min(totals_ms) / 1e3),
        "median_parts_ms": part_ms,
        "other_ms": float(np.median(totals_ms) - sum(part_ms.values())),
        "repeats": args.repeats,
        "torch_threads": args.threads,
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
                    "loadavg_before": [round(v, 2) for v in load_before], "loadavg_after": [round(v, 2) for v in load_after],
                    "note": "2 cores shared with other developers' jobs; figures are inflated by their load"},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("median_total_s", "p90_total_s", "median_parts_ms", "proposals")}, indent=2))
    return result


if __name__ == "__main__":
    main()
