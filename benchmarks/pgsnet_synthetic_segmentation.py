"""Does the segmentation branch learn? Train the default U-Net on synthetic scenes, score UOIS P/R/F on unseen ones.

Synthetic scenes (perception.pgsnet.synthetic: 8-14 boxes and upright cylinders on the shipped table,
the 1032 x 772 overhead XYZ image) are written in the training sample format; the default U-Net
trains with the real loop (``train_segmentation``) and the ``LearnedScorer`` (U-Net + mean shift)
segments held-out scenes, scored with the UOIS overlap P / R / F against the true instance images.
This is a smoke check of the branch on easy synthetic data, not a result on the project's scenes:
a short run (default 300 iterations at lr 1e-3 instead of the paper's 30k at 1e-4) on a 2-core CPU.

Run: ``PYTHONPATH=. python benchmarks/pgsnet_synthetic_segmentation.py``; writes
benchmarks/results/pgsnet_synthetic_segmentation.json (and the loss curve next to it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from executive.config import load_config
from perception.pgsnet import synthetic
from perception.pgsnet.dataset import sample_from_labels, write_sample
from perception.pgsnet.metrics import overlap_prf, summarize_overlap
from perception.pgsnet.scorer import LearnedScorer, load_models
from perception.pgsnet.train import train_segmentation

RESULTS = Path(__file__).parent / "results" / "pgsnet_synthetic_segmentation.json"


def make_scene(rng: np.random.Generator):
    objs = synthetic.random_objects(int(rng.integers(8, 15)), rng)
    sc = synthetic.render(objs, rng)
    lab = synthetic.analytic_labels(sc)
    sample = sample_from_labels(sc.cloud, lab.grasp_positive, lab.grasp_pose, lab.grasp_width, lab.grasp_score,
                                lab.suction_positive, lab.suction_pose, lab.suction_score, sc.xyz_world, sc.valid,
                                sc.seg, [o.center for o in objs], cloud_pixel=sc.cloud_pixel)
    return sample, sc


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train-scenes", type=int, default=48)
    ap.add_argument("--test-scenes", type=int, default=12)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--keep", type=Path, default=None, help="copy the trained model directory here")
    ap.add_argument("--model", type=Path, default=None,
                    help="evaluate this trained model directory (from --keep) on the same test scenes instead of training")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    ncfg = load_config().network
    tcfg = dataclasses.replace(ncfg.train_segmentation, lr=args.lr, iterations=args.iterations, num_workers=0,
                               val_fraction=0.15, plateau_patience=5, checkpoint_every=100)
    ncfg = dataclasses.replace(ncfg, train_segmentation=tcfg)
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        data, run = Path(tmp) / "train", Path(tmp) / "run"
        t = time.perf_counter()
        for i in range(args.train_scenes):
            sample = make_scene(rng)[0]  # drawn either way: the test scenes come next from the same generator
            if args.model is None:
                write_sample(data / f"scene_{i:04d}.npz", sample)
        test = [make_scene(rng) for _ in range(args.test_scenes)]
        data_s = time.perf_counter() - t
        t = time.perf_counter()
        if args.model is None:
            summary = train_segmentation(data, run, ncfg, device="cpu", seed=args.seed, progress=False)
        else:
            shutil.copytree(args.model, run)
        train_s = time.perf_counter() - t
        models = load_models(run, require=("segmentation",))
        if args.model is not None:
            summary = {k: v for k, v in models.info["segmentation"].items() if k not in ("data",)}
            train_s = None  # trained earlier (--keep), not timed here
        scorer = LearnedScorer(models)
        per_scene = []
        for sample, sc in test:
            props = scorer.predict({"cloud": sc.cloud, "xyz_world": sc.xyz_world, "valid": sc.valid,
                                  "cloud_pixel": sc.cloud_pixel})
            per_scene.append(overlap_prf(props.instance_map, sample["instance"]))
        args.out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(run / "loss_segmentation.png", args.out.with_suffix(".png"))
        if args.keep is not None:
            shutil.copytree(run, args.keep, dirs_exist_ok=True)
    overall = summarize_overlap(per_scene)
    result = {
        "what": __doc__.splitlines()[0],
        "overlap_PRF_mean": overall,
        "objects_detected_075": float(np.sum([r["detected_075"] for r in per_scene])),
        "objects_gt": float(np.sum([r["gt"] for r in per_scene])),
        "per_scene": per_scene,
        "train": {**summary, "lr": args.lr, "batch_size": tcfg.batch_size,
                  "wall_s": None if train_s is None else round(train_s, 1)},
        "data": {"train_scenes": args.train_scenes, "test_scenes": args.test_scenes, "seed": args.seed,
                 "render_s": round(data_s, 1)},
        "note": "synthetic boxes/cylinders, no sensor noise; a short CPU run on a machine shared with other developers",
    }
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(overall))
    return result


if __name__ == "__main__":
    main()
