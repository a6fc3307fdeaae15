"""Benchmark of the model-free instance segmentations on settled random simulator scenes.

Scenes: for each object count (default 14 and 20) and k = 0 .. scenes-1, seed = ``seed + 1000 * n + k``
(``np.random.default_rng(seed)`` draws the scene, settles it and adds the sensor noise):
``robot.scene.random_scene`` + ``build_scene_world``, one noisy full-resolution capture of
``perception.sensor.DepthSensor`` (1032 x 772 image, 16,384-point cloud, ``world.camera.noise`` on).
Each method runs through ``AnalyticScorer(cfg, segmentation=method).segment`` (the mission's path) and
is scored on the cloud points against the simulator's ids (``Capture.seg`` at ``cloud_pixel``):

- UOIS overlap precision / recall / F-measure (Xie et al., "Unseen Object Instance Segmentation for
  Robotic Environments", 2021): the F-measure of every (object, instance) pair of point sets,
  Hungarian matching maximizing it, P = sum of matched intersections / all instance points, R = the
  same / all object points, F = 2PR / (P + R), per scene, then the mean over scenes; plus the share
  of objects whose matched instance has F >= 0.75 (UOIS's "%75");
- ``exact``: objects that are exactly one instance holding no other object's points (table and
  unlabelled points ignored; the strict count of benchmarks/proposals.py), ``split`` objects in
  several instances, ``mixed`` instances holding several objects, ``missed`` objects with no
  instance points at all;
- the time of ``segment`` per scene (median / p90 / max [ms] over ``--repeats`` runs each).

    python benchmarks/segmentation.py [--scenes 12] [--objects 14 20] [--methods euclidean depth_edges]
                                      [--cache DIR] [--repeats 3]

``--cache DIR`` keeps the captures (``scene_<n>_<seed>.npz``) to rerun the methods without the
simulator. Writes ``benchmarks/results/segmentation[_<tag>].json`` (+ ``.md``, a table).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

from executive.config import load_config  # noqa: E402
from perception.observation import Observation  # noqa: E402
from perception.scorer import AnalyticScorer  # noqa: E402

FIRST_OBJECT = 2  #: simulator ids: 0 background, 1 table, 2.. objects


def scene_seed(base: int, n_objects: int, k: int) -> int:
    return base + 1000 * n_objects + k


def capture_scene(cfg, n_objects: int, seed: int) -> tuple[Observation, np.ndarray]:
    """The observation of a settled random scene and its ground-truth id image (H, W)."""
    from perception.sensor import DepthSensor
    from robot.scene import build_scene_world, random_scene

    rng = np.random.default_rng(seed)
    scene = random_scene(n_objects, rng, cfg)
    world = build_scene_world(cfg, scene, rng=rng)
    with DepthSensor(world, cfg) as sensor:
        cap = sensor.capture(rng=rng)
    return Observation.from_capture(cap), np.asarray(cap.seg)


def load_or_capture(cfg, n_objects: int, seed: int, cache: Path | None) -> tuple[Observation, np.ndarray]:
    path = cache / f"scene_{n_objects}_{seed}.npz" if cache is not None else None
    if path is not None and path.exists():
        d = np.load(path)
        obs = Observation(points=d["points"].astype(float), viewpoint=d["viewpoint"], point_seg=d["point_seg"],
                          depth=d["depth"], K=d["K"], T_world_camera=d["T_world_camera"],
                          xyz_image=d["xyz_image"].astype(float), cloud_pixel=d["cloud_pixel"])
        return obs, d["seg"]
    obs, seg = capture_scene(cfg, n_objects, seed)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, points=obs.points.astype(np.float32), viewpoint=obs.viewpoint, point_seg=obs.point_seg,
                 depth=obs.depth, K=obs.K, T_world_camera=obs.T_world_camera, xyz_image=obs.xyz_image.astype(np.float32),
                 cloud_pixel=obs.cloud_pixel, seg=seg)
    return obs, seg


def overlap_prf(pred: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """UOIS overlap P / R / F and the share of objects matched with F >= 0.75.

    ``pred`` (N,) instance ids (negative: no instance), ``gt`` (N,) simulator ids (>= 2: objects).
    """
    objs = np.unique(gt[gt >= FIRST_OBJECT])
    insts = np.unique(pred[pred >= 0])
    if len(objs) == 0 or len(insts) == 0:
        return {"P": 0.0, "R": 0.0, "F": 0.0, "F75": 0.0}
    gi = np.searchsorted(objs, gt)
    pi = np.searchsorted(insts, pred)
    both = (gt >= FIRST_OBJECT) & (pred >= 0)
    tp = np.zeros((len(objs), len(insts)))
    np.add.at(tp, (gi[both], pi[both]), 1.0)
    g_size = np.array([(gt == o).sum() for o in objs], dtype=float)
    p_size = np.array([(pred == i).sum() for i in insts], dtype=float)
    prec = tp / p_size[None, :]
    rec = tp / g_size[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(tp > 0, 2 * prec * rec / (prec + rec), 0.0)
    rows, cols = linear_sum_assignment(-f)
    matched_tp = tp[rows, cols].sum()
    P, R = matched_tp / p_size.sum(), matched_tp / g_size.sum()
    F = 2 * P * R / (P + R) if P + R > 0 else 0.0
    return {"P": float(P), "R": float(R), "F": float(F), "F75": float((f[rows, cols] >= 0.75).sum() / len(objs))}


def instance_counts(pred: np.ndarray, gt: np.ndarray, share: float = 0.9) -> dict[str, int]:
    """Objects exactly one pure instance, one instance up to ``share``, split, missed; instances mixing
    objects (cloud points).

    ``exact``: all the object's labelled points in one instance that holds no other object's point;
    ``one``: its largest instance holds >= ``share`` of its labelled points and is >= ``share`` this
    object, and at least half of its points are labelled (a few stray boundary points allowed).
    """
    exact = one = split = missed = 0
    objects = np.unique(gt[gt >= FIRST_OBJECT])
    for k in objects:
        own = gt == k
        labels, counts = np.unique(pred[own & (pred >= 0)], return_counts=True)
        split += len(labels) > 1
        missed += len(labels) == 0
        if len(labels) == 0:
            continue
        best = labels[np.argmax(counts)]
        inst = pred == best
        exact += len(labels) == 1 and set(np.unique(gt[inst]).tolist()) <= {0, 1, int(k)}
        n_lab, n_best = counts.sum(), counts.max()
        one += n_best >= share * n_lab and n_best >= share * inst.sum() and n_lab >= 0.5 * own.sum()
    mixed = 0
    for i in np.unique(pred[pred >= 0]):
        owners = np.unique(gt[pred == i])
        mixed += int((owners >= FIRST_OBJECT).sum() > 1)
    return {"objects": int(len(objects)), "exact": int(exact), "one": int(one), "split": int(split), "mixed": int(mixed),
            "missed": int(missed)}


def run(cfg, methods, object_counts, n_scenes, base_seed, cache, repeats, verbose=True) -> dict:
    scorers = {m: AnalyticScorer(cfg, segmentation=m) for m in methods}
    per = {m: {"scenes": [], "time_ms": []} for m in methods}
    seeds = {}
    for n in object_counts:
        seeds[n] = [scene_seed(base_seed, n, k) for k in range(n_scenes)]
        for seed in seeds[n]:
            obs, _ = load_or_capture(cfg, n, seed, cache)
            line = [f"n={n} seed={seed}"]
            for m, scorer in scorers.items():
                times = []
                for _ in range(repeats):
                    t = time.perf_counter()
                    seg = scorer.segment(obs)
                    times.append((time.perf_counter() - t) * 1000.0)
                s = overlap_prf(seg.labels, obs.point_seg) | instance_counts(seg.labels, obs.point_seg)
                s |= {"objects_in_scene": n, "seed": seed, "instances": len(seg.instances), "time_ms": float(np.median(times))}
                per[m]["scenes"].append(s)
                per[m]["time_ms"] += times
                line.append(f"{m}: F {s['F']:.3f} one {s['one']} exact {s['exact']}/{s['objects']} inst {s['instances']} {np.median(times):.0f} ms")
            if verbose:
                print(" | ".join(line), flush=True)
    summary = {}
    for m in methods:
        sc = per[m]["scenes"]
        rows = {}
        for n in list(object_counts) + ["all"]:
            sel = [s for s in sc if n == "all" or s["objects_in_scene"] == n]
            tot = {k: int(sum(s[k] for s in sel)) for k in ("objects", "exact", "one", "split", "mixed", "missed")}
            rows[str(n)] = {k: round(float(np.mean([s[k] for s in sel])), 4) for k in ("P", "R", "F", "F75")} | tot | {
                "exact_share": round(tot["exact"] / max(tot["objects"], 1), 4),
                "one_share": round(tot["one"] / max(tot["objects"], 1), 4),
                "instances_per_scene": round(float(np.mean([s["instances"] for s in sel])), 2)}
        t = np.asarray(per[m]["time_ms"])
        summary[m] = {"by_objects": rows, "time_ms": {"median": round(float(np.median(t)), 1),
                                                       "p90": round(float(np.percentile(t, 90)), 1),
                                                       "max": round(float(t.max()), 1)},
                      "scenes": sc}
    return {"seeds": seeds, "methods": summary}


def markdown(result: dict) -> str:
    lines = ["| method | objects | scenes | P | R | F | F>=0.75 | one instance (90 %) | exactly one instance | split | mixed instances | time median / p90 [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for m, s in result["methods"].items():
        for n, r in s["by_objects"].items():
            seeds = {str(c): v for c, v in result["seeds"].items()}  # int keys, or str ones read back from JSON
            k = len(seeds[n]) if n != "all" else sum(len(v) for v in seeds.values())
            lines.append(f"| {m} | {n} | {k} | {r['P']:.3f} | {r['R']:.3f} | {r['F']:.3f} | {r['F75']:.3f} | "
                         f"{r['one']}/{r['objects']} ({100 * r['one_share']:.1f} %) | "
                         f"{r['exact']}/{r['objects']} ({100 * r['exact_share']:.1f} %) | {r['split']} | {r['mixed']} | "
                         f"{s['time_ms']['median']:.0f} / {s['time_ms']['p90']:.0f} |")
    return "\n".join(lines) + "\n"


LEGEND = """P / R / F: UOIS overlap precision, recall and F-measure on the cloud points (Hungarian matching of
instances to objects by F), mean over scenes; F>=0.75: share of objects whose matched instance has F >= 0.75;
one instance (90 %): the object's largest instance holds >= 90 % of its labelled points and is >= 90 % this
object; exactly one instance: all its labelled points in one instance holding no other object's point (one
stray boundary point fails it); split: objects with points in several instances; mixed: instances holding
points of several objects (both strict, boundary points count); time: `segment` per scene (16,384 points,
1032 x 772 image), all scenes together.
"""


def write_markdown(result: dict, path: Path) -> str:
    """Write the table, the legend and the machine's load to ``path``; returns the table."""
    table = markdown(result)
    m = result["machine"]
    path.write_text("# Instance segmentation benchmark\n\n" + f"`{result['command']}`\n\n" + table + "\n" + LEGEND
                    + f"\nLoad average (1, 5, 15 min) before {m['load_avg_1m_5m_15m_before']}, after "
                      f"{m['load_avg_1m_5m_15m_after']} on {m['cpus']} cores shared with other developers' jobs.\n")
    return table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="scenes per object count")
    ap.add_argument("--objects", type=int, nargs="+", default=[14, 20])
    ap.add_argument("--methods", nargs="+", default=["euclidean", "depth_edges"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=None, help="directory keeping the captures")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    ap.add_argument("--tag", default="", help="suffix of the result files (segmentation_<tag>.json)")
    args = ap.parse_args(argv)
    cfg = load_config()
    load_start = os.getloadavg()
    result = run(cfg, args.methods, args.objects, args.scenes, args.seed, args.cache, args.repeats)
    result = {
        "what": "model-free instance segmentation on settled random simulator scenes, noisy 1032x772 captures, "
                "16,384-point clouds; scored on the cloud points against the simulator's ids (see the script's doc)",
        "command": "python benchmarks/segmentation.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "objects": args.objects, "scenes_per_count": args.scenes, "seed": args.seed, "repeats": args.repeats,
    } | result | {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "load_avg_1m_5m_15m_before": [round(v, 2) for v in load_start],
                    "load_avg_1m_5m_15m_after": [round(v, 2) for v in os.getloadavg()],
                    "note": "shared 2-core development machine with other developers' jobs running: times are inflated"},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "segmentation" + (f"_{args.tag}" if args.tag else "")
    (args.out / f"{stem}.json").write_text(json.dumps(result, indent=1))
    table = write_markdown(result, args.out / f"{stem}.md")
    print(table)
    print(f"wrote {args.out / (stem + '.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
