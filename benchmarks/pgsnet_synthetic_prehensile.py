"""Does the prehensile branch learn? Train the tiny network on synthetic scenes, score grasp / suction AP on unseen ones.

Small synthetic scenes (perception.pgsnet.synthetic.synthetic_sample: 3-6 boxes and upright
cylinders on a 0.25 x 0.30 m table, 1,536 points) with the analytic per-point targets; the tiny
network (``tiny_network_config``; the full one is too slow to train on this 2-core CPU) trains with
the real loop (``train_prehensile``, augmentation on). On held-out scenes the ``LearnedScorer``'s
grasps and suctions are scored with GraspNet-style AP (analytic minimum force-closure friction of
each predicted grasp, ``synthetic.grasp_min_friction``) and SuctionNet-style AP (analytic seal
quality, ``synthetic.suction_quality``), next to two references on the same scenes: random proposals
(random cloud points, top-down, random yaw, full opening, random confidence) and the analytic labels
themselves ranked by their scores (an upper reference). A smoke check on easy synthetic data, not
the project's evaluation.

Run: ``PYTHONPATH=. python benchmarks/pgsnet_synthetic_prehensile.py``; writes
benchmarks/results/pgsnet_synthetic_prehensile.json (and the loss curve next to it).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from executive.config import load_config
from perception.pgsnet import synthetic
from perception.pgsnet.bins import pose_from_params
from perception.pgsnet.dataset import write_sample
from perception.pgsnet.metrics import grasp_ap_table, suction_ap_table, summarize_grasp_tables, summarize_suction_tables
from perception.pgsnet.scorer import LearnedScorer, load_models
from perception.pgsnet.train import train_prehensile

RESULTS = Path(__file__).parent / "results" / "pgsnet_synthetic_prehensile.json"


def random_proposals(sc, rng, n=100):
    idx = rng.choice(len(sc.cloud), size=n, replace=False)
    ang = np.column_stack([np.zeros(n), np.full(n, math.pi / 2), rng.uniform(-math.pi, math.pi, n)])
    T = pose_from_params(sc.cloud[idx].astype(np.float64), ang)
    return T, np.full(n, 0.05), rng.random(n)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train-scenes", type=int, default=64)
    ap.add_argument("--test-scenes", type=int, default=16)
    ap.add_argument("--iterations", type=int, default=800)
    ap.add_argument("--patience", type=int, default=15, help="plateau patience [epochs] of the lr schedule")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    tiny = synthetic.tiny_network_config(load_config().network)
    # epochs are ~7 iterations here: a patience of 3 epochs would cut the lr 10x every ~20 iterations
    tcfg = dataclasses.replace(tiny.train_prehensile, iterations=args.iterations, num_workers=0, val_fraction=0.15,
                               checkpoint_every=200, plateau_patience=args.patience)
    tiny = dataclasses.replace(tiny, train_prehensile=tcfg)
    rng = np.random.default_rng(args.seed)
    tables = {m: {"grasp": [], "suction": []} for m in ("learned", "random", "labels")}
    with tempfile.TemporaryDirectory() as tmp:
        data, run = Path(tmp) / "train", Path(tmp) / "run"
        for i in range(args.train_scenes):
            write_sample(data / f"scene_{i:04d}.npz", synthetic.synthetic_sample(rng, n_objects=int(rng.integers(3, 7)))[0])
        test = [synthetic.synthetic_sample(rng, n_objects=int(rng.integers(3, 7))) for _ in range(args.test_scenes)]
        t = time.perf_counter()
        summary = train_prehensile(data, run, tiny, device="cpu", seed=args.seed, progress=False)
        train_s = time.perf_counter() - t
        scorer = LearnedScorer(load_models(run, require=("prehensile",)))
        counts = {"grasps": [], "suctions": []}
        for sample, sc, lab in test:
            p = scorer.prehensile(sc.cloud)
            counts["grasps"].append(len(p["grasp_poses"]))
            counts["suctions"].append(len(p["suction_poses"]))
            tables["learned"]["grasp"].append(grasp_ap_table(p["grasp_scores"], synthetic.grasp_min_friction(sc, p["grasp_poses"], p["grasp_widths"])))
            tables["learned"]["suction"].append(suction_ap_table(p["suction_scores"], synthetic.suction_quality(sc, p["suction_poses"])))
            T, w, conf = random_proposals(sc, rng)
            tables["random"]["grasp"].append(grasp_ap_table(conf, synthetic.grasp_min_friction(sc, T, w)))
            tables["random"]["suction"].append(suction_ap_table(conf, synthetic.suction_quality(sc, T)))
            g = np.flatnonzero(lab.grasp_positive)
            s = np.flatnonzero(lab.suction_positive)
            tables["labels"]["grasp"].append(grasp_ap_table(lab.grasp_score[g], synthetic.grasp_min_friction(sc, lab.grasp_pose[g], lab.grasp_width[g])))
            tables["labels"]["suction"].append(suction_ap_table(lab.suction_score[s], synthetic.suction_quality(sc, lab.suction_pose[s])))
        args.out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(run / "loss_prehensile.png", args.out.with_suffix(".png"))
        with open(run / "metrics_prehensile.csv") as f:
            lrs = [(int(r["step"]), float(r["lr"])) for r in csv.DictReader(f)]
        lr_changes = [lrs[0]] + [b for a, b in zip(lrs, lrs[1:]) if b[1] != a[1]]
    result = {
        "what": __doc__.splitlines()[0],
        "grasp_AP": {m: summarize_grasp_tables(t["grasp"]) for m, t in tables.items()},
        "suction_AP": {m: summarize_suction_tables(t["suction"]) for m, t in tables.items()},
        "learned_proposals_per_scene": {k: float(np.mean(v)) for k, v in counts.items()},
        "train": {**summary, "lr": tcfg.lr, "lr_schedule_step_lr": lr_changes, "plateau_patience_epochs": tcfg.plateau_patience,
                  "batch_size": tcfg.batch_size, "wall_s": round(train_s, 1)},
        "data": {"train_scenes": args.train_scenes, "test_scenes": args.test_scenes, "seed": args.seed},
        "note": ("tiny network, synthetic boxes/cylinders, analytic checks that ignore collisions with other objects; "
                 "AP as fractions (x100 for the papers' numbers); a CPU machine shared with other developers"),
    }
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({"grasp_AP": result["grasp_AP"], "suction_AP": result["suction_AP"]}, indent=1))
    return result


if __name__ == "__main__":
    main()
