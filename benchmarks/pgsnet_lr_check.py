"""Is the paper's prehensile learning rate (0.02) sane with Adam? A small-scale check.

The paper trains the prehensile branch with Adam at lr 0.02 (divided by 10 on plateau). That is ten
times Adam's usual 1e-3 scale. This script trains the tiny network (perception.pgsnet.synthetic's
``tiny_network_config``: 1,536 points, narrow MLPs; the full model is too slow to train several times
on this 2-core CPU) on synthetic scenes with the real training loop at several learning rates, the
same seed, data and iterations, and records the training and validation loss curves.

Run: ``PYTHONPATH=. python benchmarks/pgsnet_lr_check.py``; writes benchmarks/results/pgsnet_lr.json.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from executive.config import load_config
from perception.pgsnet.dataset import write_sample
from perception.pgsnet.synthetic import synthetic_sample, tiny_network_config
from perception.pgsnet.train import train_prehensile

RESULTS = Path(__file__).parent / "results" / "pgsnet_lr.json"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lrs", type=float, nargs="+", default=[0.02, 0.002, 0.0005])
    ap.add_argument("--scenes", type=int, default=32)
    ap.add_argument("--iterations", type=int, default=240)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    base = tiny_network_config(load_config().network)
    results = {"what": __doc__.splitlines()[0], "scenes": args.scenes, "iterations": args.iterations,
               "batch_size": base.train_prehensile.batch_size, "seed": args.seed, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        rng = np.random.default_rng(args.seed)
        for i in range(args.scenes):
            write_sample(data / f"scene_{i:04d}.npz", synthetic_sample(rng, n_objects=int(rng.integers(3, 7)))[0])
        for lr in args.lrs:
            tcfg = dataclasses.replace(base.train_prehensile, lr=lr, iterations=args.iterations, val_fraction=0.25,
                                       num_workers=0, plateau_patience=1000, checkpoint_every=10_000)
            ncfg = dataclasses.replace(base, train_prehensile=tcfg)
            out = Path(tmp) / f"lr_{lr}"
            t = time.perf_counter()
            summary = train_prehensile(data, out, ncfg, device="cpu", seed=args.seed, progress=False)
            rows = list(csv.DictReader(open(out / "metrics_prehensile.csv")))
            curve = [{"step": int(r["step"]), "train_total": float(r["train_total"]),
                      "val_total": float(r["val_total"])} for r in rows]
            vals = [c["val_total"] for c in curve]
            results["runs"][str(lr)] = {
                "final_val_total": summary["val"]["total"],
                "best_val_total": float(np.nanmin(vals)),
                "final_val_terms": summary["val"],
                "diverged": bool(not np.isfinite(summary["val"]["total"])),
                "first_epoch_train_total": curve[0]["train_total"],
                "curve": curve,
                "wall_s": round(time.perf_counter() - t, 1),
            }
            print(f"lr {lr}: final val {summary['val']['total']:.4f}, best {np.nanmin(vals):.4f}")
    best = min(results["runs"], key=lambda k: results["runs"][k]["final_val_total"])
    results["best_lr"] = float(best)
    results["note"] = ("tiny model on synthetic scenes; machine shared with other developers (wall times inflated); "
                       "the full-size model was not compared")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    return results


if __name__ == "__main__":
    main()
