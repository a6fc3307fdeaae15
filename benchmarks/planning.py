"""Motion-layer benchmark: IK success and time per solver, pick-motion latency in cluttered scenes,
TOPPRA / Ruckig times, executed durations against the TOPPRA optimum, and the reachability map.

    python benchmarks/planning.py [--poses 1000] [--scenes 10] [--sensor-scenes 3] [--objects 20] [--quick]

1. IK: per solver and arm, ``--poses`` random reachable poses (TCP poses of uniformly random joint
   configurations clear of the body, the other arm at home, the table and the bins), solved exactly
   (no tool symmetry) from the home configuration within the configured budget (5 ms).
2. Pick motions (IK + plan + timing, from home, 8 cm straight approach) to every object of
   ``--scenes`` box-clutter scenes (``planning.synthetic_scene``) and ``--sensor-scenes`` library
   scenes dropped and settled by ``robot.scene``, whose clouds and pick targets come from the
   depth sensor (targets from the segmented points of each object). Left arm (suction) for y > 0.
3. Timing: TOPPRA and Ruckig (through rest) on the planned paths; the returned TOPPRA trajectory's
   duration against the TOPPRA optimum at the full limits; a sample executed by the MuJoCo backend.
4. The reachability map: build time (or cache load) and the time to filter 10,000 poses.

Writes ``benchmarks/results/planning.md`` (table) and ``planning.json`` (numbers).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from executive.config import load_config  # noqa: E402
from planning.collision_world import CollisionWorld  # noqa: E402
from planning.ik import Symmetry, ToolTarget, make_ik_solver  # noqa: E402
from planning.ik.seeds import home_configuration  # noqa: E402
from planning.motion import MotionPlanner, PlanRequest  # noqa: E402
from planning.reachability import Reachability  # noqa: E402
from planning.retime import make_retimer  # noqa: E402
from planning.retime.blended_path import BlendedPath  # noqa: E402
from planning.synthetic_scene import GRIP_DEPTH, GRIP_MIN_Z, box_clutter, pick_targets  # noqa: E402
from robot.model import RobotModel  # noqa: E402
from robot.transforms import make_T, rot_z  # noqa: E402
from robot.world import World, description_from_config  # noqa: E402


def stats(values) -> dict:
    v = np.asarray(values, float)
    if len(v) == 0:
        return {"n": 0}
    return {"n": int(len(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "mean": float(v.mean()), "max": float(v.max())}


# ------------------------------------------------------------------------------------------ IK
def random_reachable_poses(cfg, robot, home, arm, n, rng):
    checker = CollisionWorld(robot, cfg).checker(arm)
    lim = robot.limits(arm)
    out = []
    while len(out) < n:
        q = home.copy()
        q[robot.q_indices(arm)] = rng.uniform(lim.lower, lim.upper)
        if checker.is_valid(q):
            out.append(robot.fk(q, robot.tcp_frame(arm)))
    return out


def bench_ik(cfg, robot, home, n, repeats) -> dict:
    results = {}
    for arm in ("left", "right"):
        poses = random_reachable_poses(cfg, robot, home, arm, n, np.random.default_rng(100 + (arm == "right")))
        for name in ("placo", "pinocchio"):
            ik = make_ik_solver(cfg, robot, arm, solver=name)
            ik.solve(ToolTarget(poses[0], Symmetry.NONE), home)  # warm up
            runs = []
            for _ in range(repeats):  # the same poses again: how much the shared machine moves the numbers
                times, cpu, ok, statuses = [], [], 0, Counter()
                load = os.getloadavg()[0]
                for i, T in enumerate(poses):
                    c0 = time.process_time()
                    r = ik.solve(ToolTarget(T, Symmetry.NONE), home, rng=np.random.default_rng(i))
                    cpu.append((time.process_time() - c0) * 1000)
                    times.append(r.time_s * 1000)
                    ok += r.success
                    statuses[r.status.value] += 1
                runs.append((ok / n, times, cpu, statuses, load))
            runs.sort(key=lambda run: run[0])
            ok_rate, times, cpu, statuses, load = runs[len(runs) // 2]  # the median run
            ok = int(round(ok_rate * n))
            # The same poses with a 20 ms budget: what the solver does when the machine is not the limit.
            ok20 = sum(ik.solve(ToolTarget(T, Symmetry.NONE), home, rng=np.random.default_rng(i), time_budget_s=0.02).success
                       for i, T in enumerate(poses))
            results[f"{name}/{arm}"] = {"success": ok / n, "success_runs": [run[0] for run in runs], "success_20ms": ok20 / n,
                                        "time_ms": stats(times), "cpu_ms": stats(cpu), "status": dict(statuses),
                                        "load_avg_1min": load}
            print(f"IK {name:9s} {arm:5s}: {ok / n:.2%} in {cfg.planning.ik.time_budget_ms} ms, "
                  f"median {np.median(times):.2f} ms, p95 {np.percentile(times, 95):.2f} ms", flush=True)
    return results


# ------------------------------------------------------------------------------------------ picks
def sensor_scene_targets(cfg, n_objects, seed):
    """A settled library scene, its sensor cloud and a pick target per object from its segmented points."""
    from perception.capture import SEG_FIRST_OBJECT
    from perception.sensor import DepthSensor
    from robot.scene import build_scene_world, random_scene

    rng = np.random.default_rng(seed)
    scene = random_scene(n_objects, rng, cfg)
    world = build_scene_world(cfg, scene, rng)
    with DepthSensor(world, cfg) as sensor:
        cap = sensor.capture(rng=rng)
    cloud = np.asarray(cap.cloud, float)
    labels = cap.seg[cap.cloud_pixel[:, 0], cap.cloud_pixel[:, 1]]
    targets = []
    for k in range(len(scene.objects)):
        pts = cloud[labels == SEG_FIRST_OBJECT + k]
        if len(pts) < 20:
            continue
        top = pts[pts[:, 2] >= pts[:, 2].max() - 0.01]
        c = top[:, :2].mean(axis=0)
        arm = "left" if c[1] > 0 else "right"
        z_top = float(pts[:, 2].max())
        if arm == "left":
            targets.append((arm, make_T(np.diag([1.0, -1.0, -1.0]), [c[0], c[1], z_top])))
        else:
            # Close across the top's minor axis (TCP y = closing direction).
            cov = np.cov((top[:, :2] - c).T) if len(top) > 2 else np.eye(2)
            minor = np.linalg.eigh(cov)[1][:, 0]
            yaw = float(np.arctan2(-minor[0], minor[1]))  # rpy [pi, 0, yaw]: TCP y = (sin yaw, -cos yaw)
            targets.append((arm, make_T(rot_z(yaw) @ np.diag([1.0, -1.0, -1.0]), [c[0], c[1], max(z_top - GRIP_DEPTH, GRIP_MIN_Z)])))
    return cloud, targets


def bench_picks(cfg, planner, home, scenes, sensor_scenes, n_objects) -> dict:
    records = []
    jobs = []
    for s in range(scenes):
        clutter = box_clutter(cfg, n_objects, np.random.default_rng(1000 + s))
        for obj in clutter.objects:
            arm = "left" if obj.T_world_object[1, 3] > 0 else "right"
            jobs.append(("boxes", s, clutter.cloud, arm, pick_targets(obj, planner.robot.desc.tools[arm].kind)))
    if sensor_scenes:
        try:
            for s in range(sensor_scenes):
                t0 = time.perf_counter()
                cloud, targets = sensor_scene_targets(cfg, n_objects, 2000 + s)
                print(f"sensor scene {s}: {len(targets)} targets, {len(cloud)} points ({time.perf_counter() - t0:.1f} s)", flush=True)
                jobs += [("sensor", s, cloud, arm, T) for arm, T in targets]
        except ImportError as e:
            print(f"sensor scenes skipped ({e})")
    # Warm up (first plan builds solvers, retimers and caches).
    planner.plan(PlanRequest("left", home, target=jobs[0][4], approach=0.08, cloud=jobs[0][2]))
    planner.plan(PlanRequest("right", home, target=jobs[0][4], approach=0.08, cloud=jobs[0][2]))
    for i, (kind, s, cloud, arm, T) in enumerate(jobs):
        planner.world(cloud, home)  # the scene's collision world is built once per perception, not per motion
        r = planner.plan(PlanRequest(arm, home, target=T, approach=cfg.planning.cartesian.approach_distance, cloud=cloud, seed=i))
        records.append({"kind": kind, "scene": s, "arm": arm, "status": r.status.value, "stage": r.stage,
                        "ms": r.timings_ms, "path": None if r.path is None else r.path.tolist(),
                        "duration": r.trajectory.duration if r.success else None})
    out = {}
    for kind in ("boxes", "sensor", "all"):
        rec = [r for r in records if kind in ("all", r["kind"])]
        if not rec:
            continue
        ok = [r for r in rec if r["status"] == "success"]
        out[kind] = {
            "attempts": len(rec), "planned": len(ok), "status": dict(Counter(r["status"] for r in rec)),
            "total_ms_success": stats([r["ms"]["total"] for r in ok]),
            "total_ms_all": stats([sum(r["ms"].get(k, 0.0) for k in ("ik", "plan", "timing")) for r in rec]),
            "stage_ms": {k: stats([r["ms"][k] for r in ok]) for k in ("ik", "plan", "timing")},
            "trajectory_s": stats([r["duration"] for r in ok]),
        }
        o = out[kind]
        print(f"picks {kind:6s}: {len(ok)}/{len(rec)} planned; total median {o['total_ms_success'].get('median', 0):.1f} ms, "
              f"p95 {o['total_ms_success'].get('p95', 0):.1f} ms; statuses {o['status']}", flush=True)
    return {"summary": out, "paths": [(r["arm"], r["path"]) for r in records if r["path"] is not None]}


# ------------------------------------------------------------------------------------------ timing
def bench_timing(cfg, robot, paths, execute: int) -> dict:
    toppra_ms, ruckig_ms, ratio_sampled, ratio_ruckig = [], [], [], []
    optimal_by_path = []
    for arm, W in paths:
        W = np.asarray(W)
        tr = make_retimer(cfg, robot, arm, "toppra")
        rk = make_retimer(cfg, robot, arm, "ruckig")
        a = tr.retime(W)
        b = rk.retime(W)
        if not (a.success and b.success):
            continue
        toppra_ms.append(a.time_s * 1000)
        ruckig_ms.append(b.time_s * 1000)
        optimum = tr.parameterize(BlendedPath(W, cfg.planning.timing.max_deviation), 1.0).duration
        optimal_by_path.append((arm, W, a.trajectory, optimum))
        ratio_sampled.append(a.trajectory.duration / optimum)
        ratio_ruckig.append(b.trajectory.duration / optimum)
    executed = []
    if execute and optimal_by_path:
        from robot.backends.registry import make_backend

        for arm, W, traj, optimum in optimal_by_path[:execute]:
            world = World.build(cfg)
            backend = make_backend("mujoco", world, cfg)
            q0 = world.data.qpos[[world.model.jnt_qposadr[world.model.joint(n).id] for n in traj.joint_names]]
            if np.max(np.abs(q0 - traj.q[0])) > 1e-6:
                continue
            t0 = backend.time_s
            backend.start(traj)
            backend.run_until_idle(timeout_s=traj.duration + 5.0)
            status = backend.motion(arm)
            executed.append({"ok": status.succeeded, "executed_s": backend.time_s - t0, "optimal_s": optimum,
                             "trajectory_s": traj.duration, "reason": status.reason})
    return {"toppra_ms": stats(toppra_ms), "ruckig_ms": stats(ruckig_ms),
            "toppra_sampled_over_optimal": stats(ratio_sampled), "ruckig_over_toppra_optimal": stats(ratio_ruckig),
            "executed": executed,
            "executed_over_optimal": stats([e["executed_s"] / e["optimal_s"] for e in executed if e["ok"]])}


# ------------------------------------------------------------------------------------------ map
def bench_map(cfg, robot) -> dict:
    t0 = time.perf_counter()
    reach = Reachability.load_or_build(robot, cfg)
    load_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    n = 10000
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = np.diag([1.0, -1.0, -1.0])
    (x0, x1), (y0, y1) = cfg.world.table.x_range, cfg.world.table.y_range
    T[:, :3, 3] = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(0.02, 0.2, n)])
    T[:, :3, :3] = np.einsum("nij,jk->nik", np.array([rot_z(a) for a in rng.uniform(-np.pi, np.pi, n)]), np.diag([1.0, -1.0, -1.0]))
    reach.reachable("left", T[:10])
    times = []
    for _ in range(5):
        t = time.perf_counter()
        reach.reachable("left", T)
        times.append((time.perf_counter() - t) * 1000)
    out = {"load_or_build_s": load_s, "query_10k_ms": float(np.median(times)),
           "cells": {arm: int(np.prod(m.grid.shape)) for arm, m in reach.maps.items()},
           "reachable_fraction": {arm: m.fraction for arm, m in reach.maps.items()},
           "build_s": {arm: m.build_s for arm, m in reach.maps.items()}}
    print(f"map: {out}", flush=True)
    return out


# ------------------------------------------------------------------------------------------ report
def write_report(results: dict, path: Path) -> None:
    ik, picks, timing, mp = results["ik"], results["picks"]["summary"], results["timing"], results["map"]
    budget = results["config"]["ik_budget_ms"]
    lines = [
        "# Motion-layer benchmark (`benchmarks/planning.py`)",
        "",
        f"Command: `{results['command']}`. Machine: {results['machine']}. **Caveat:** the budgets are wall time;",
        "on the shared development machine other jobs inflate the times and make them noisy (the same IK run",
        "varied by up to 2x between runs on a busy machine): the load column says how busy it was.",
        "",
        f"## IK: {results['config']['poses']} random reachable poses per arm, exact pose, {budget} ms budget, {results['config']['repeats']} runs",
        "",
        "| solver / arm | success in 5 ms (median run) | all runs | median [ms] | p95 [ms] | mean [ms] | CPU median / p95 [ms] | success in 20 ms | load (1 min) | outcomes (5 ms) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, r in ik.items():
        t, c = r["time_ms"], r["cpu_ms"]
        runs = ", ".join(f"{x * 100:.1f}" for x in r["success_runs"])
        lines.append(f"| {key} | {r['success'] * 100:.1f} % | {runs} | {t['median']:.2f} | {t['p95']:.2f} | {t['mean']:.2f} | "
                     f"{c['median']:.2f} / {c['p95']:.2f} | {r['success_20ms'] * 100:.1f} % | {r['load_avg_1min']:.1f} | {r['status']} |")
    lines += ["", "Target: at least 99.5 % within 5 ms per pose. The budget is wall time, so with the other developers'",
              "processes on the 2 cores (load column) part of it goes to them; the CPU column is this process's own time.", "",
              "## Pick motions: IK + plan + timing (from home, 8 cm straight approach, 20-object scenes)", "",
              "| scenes | attempts | planned | total median [ms] | total p95 [ms] | ik / plan / timing median [ms] | all attempts median / p95 [ms] | outcomes |",
              "|---|---|---|---|---|---|---|---|"]
    for kind, o in picks.items():
        s, a, st = o["total_ms_success"], o["total_ms_all"], o["stage_ms"]
        if s.get("n", 0) == 0:
            continue
        lines.append(f"| {kind} | {o['attempts']} | {o['planned']} | {s['median']:.1f} | {s['p95']:.1f} | "
                     f"{st['ik']['median']:.1f} / {st['plan']['median']:.1f} / {st['timing']['median']:.1f} | "
                     f"{a['median']:.1f} / {a['p95']:.1f} | {o['status']} |")
    lines += ["", "Target: median at most 20 ms, p95 at most 100 ms. `boxes`: synthetic box clutter with a sampled",
              "top-view cloud; `sensor`: library objects dropped and settled by `robot.scene`, cloud and targets from",
              "the depth sensor (segmented points). Failures are expected outcomes (a neighbour in the way of the",
              "gripper housing, targets beyond the arm's reach), reported by stage.", "",
              "## Timing", "",
              "| | median | p95 |", "|---|---|---|",
              f"| TOPPRA time [ms] | {timing['toppra_ms'].get('median', 0):.2f} | {timing['toppra_ms'].get('p95', 0):.2f} |",
              f"| Ruckig (through rest) time [ms] | {timing['ruckig_ms'].get('median', 0):.2f} | {timing['ruckig_ms'].get('p95', 0):.2f} |",
              f"| returned TOPPRA trajectory / TOPPRA optimum at full limits | {timing['toppra_sampled_over_optimal'].get('median', 0):.3f} | {timing['toppra_sampled_over_optimal'].get('p95', 0):.3f} |",
              f"| Ruckig through rest / TOPPRA optimum | {timing['ruckig_over_toppra_optimal'].get('median', 0):.3f} | {timing['ruckig_over_toppra_optimal'].get('p95', 0):.3f} |"]
    e = timing["executed_over_optimal"]
    if e.get("n", 0):
        lines.append(f"| executed by the MuJoCo backend (until settled) / TOPPRA optimum, {e['n']} motions | {e['median']:.3f} | {e['p95']:.3f} |")
    lines += ["", "Target: executed duration within 5 % of the TOPPRA time-optimal duration. The returned trajectory is",
              f"planned at `limit_margin` = {results['config']['limit_margin']} of the limits and rounded up to the 4 ms control",
              "period; the backend's duration includes its settle check (within 1 mrad and 0.02 rad/s).", "",
              "## Reachability map", "",
              f"Cells per arm: {mp['cells']}; reachable fraction: {', '.join(f'{k} {v:.2f}' for k, v in mp['reachable_fraction'].items())};",
              f"build time [s]: {', '.join(f'{k} {v:.1f}' for k, v in mp['build_s'].items())} (cached on disk afterwards; this run's load: {mp['load_or_build_s']:.1f} s);",
              f"filtering 10,000 poses: {mp['query_10k_ms']:.2f} ms.", ""]
    path.write_text("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--sensor-scenes", type=int, default=3)
    ap.add_argument("--objects", type=int, default=20)
    ap.add_argument("--execute", type=int, default=10, help="trajectories executed by the MuJoCo backend")
    ap.add_argument("--repeats", type=int, default=3, help="IK runs over the same poses (the median run is reported)")
    ap.add_argument("--quick", action="store_true", help="100 poses, 2 scenes, 1 sensor scene, 3 executions")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args()
    if args.quick:
        args.poses, args.scenes, args.sensor_scenes, args.execute, args.repeats = 100, 2, 1, 3, 1
    cfg = load_config()
    robot = RobotModel(description_from_config(cfg))
    home = home_configuration(robot, cfg)
    planner = MotionPlanner(cfg, robot)
    t0 = time.time()
    results = {"command": "python " + " ".join(["benchmarks/planning.py", *sys.argv[1:]]),
               "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores, Python {platform.python_version()}",
               "config": {"poses": args.poses, "repeats": args.repeats, "ik_budget_ms": cfg.planning.ik.time_budget_ms, "limit_margin": cfg.planning.timing.limit_margin}}
    results["map"] = bench_map(cfg, robot)
    results["ik"] = bench_ik(cfg, robot, home, args.poses, args.repeats)
    results["picks"] = bench_picks(cfg, planner, home, args.scenes, args.sensor_scenes, args.objects)
    results["timing"] = bench_timing(cfg, robot, results["picks"]["paths"], args.execute)
    results["wall_s"] = time.time() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    slim = {k: v for k, v in results.items() if k != "picks"}
    slim["picks"] = results["picks"]["summary"]
    (args.out / "planning.json").write_text(json.dumps(slim, indent=1, default=float))
    write_report(results, args.out / "planning.md")
    print(f"wrote {args.out / 'planning.md'} ({results['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
