"""One benchmark run in a worker: build the config, the scene and a :class:`executive.mission.Mission`, run it.

This module imports nothing heavy at the top: :func:`init_worker` must set the process environment
(``MUJOCO_GL=egl`` for headless rendering) before MuJoCo is imported in a freshly spawned worker process.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections import Counter

#: Environment of a pooled worker, set before anything heavy is imported (values already set win).
#: Thread counts (OMP_NUM_THREADS and the like) are left as they are, so that a pooled run computes
#: with the same numerical libraries' settings as ``pgs clear`` of its seed or a ``--workers 1`` sweep.
WORKER_ENV = {
    "MUJOCO_GL": "egl",  # headless OpenGL for the depth sensor's renderer
}


def init_worker() -> None:
    """The first thing a worker does: set :data:`WORKER_ENV`."""
    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)


def init_pool_worker() -> None:
    """Process-pool initializer: :func:`init_worker`, and Ctrl-C (SIGINT to the terminal's process group)
    is left to the parent, which stops the pool's workers itself."""
    import signal

    init_worker()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_one(run) -> dict:
    """Clear the run's scene; returns its ``results.jsonl`` record (see :func:`make_record`)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import json

    import numpy as np

    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import random_scene

    t0 = time.perf_counter()
    load_start = os.getloadavg()[0]
    cfg = load_config(None, overrides=json.loads(run.config_json))
    scene = random_scene(run.objects, np.random.default_rng(run.seed), cfg)
    mission = Mission(cfg, scene, seed=run.seed, method=run.method, scorer=run.scorer, max_attempts=run.max_attempts,
                      out_dir=run.log_dir)
    setup_s = time.perf_counter() - t0
    scene_facts = {"scene_digest": scene_digest(scene),
                   "settled_digest": poses_digest(mission.backend.object_poses()),
                   "scene_families": dict(sorted(Counter(o.family or o.shape for o in scene.objects).items()))}
    try:
        summary = mission.run()
    except BaseException:
        mission.release()
        raise
    record = make_record(run, summary, mission, setup_s=setup_s, run_s=time.perf_counter() - t0,
                         load=(load_start, os.getloadavg()[0]))
    record.update(scene_facts)
    return record


def _digest(items) -> str:
    import hashlib
    import json

    return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()[:16]


def scene_digest(scene) -> str:
    """A hash of a drawn scene: every object's name, family, shape, size, mass, friction, porosity and
    drop pose (to 1e-6 m / 1e-6), to show that the methods of one repeat cleared the same scene."""
    import numpy as np

    return _digest([[o.name, o.family, o.shape, np.round(np.asarray(o.size, float), 6).tolist(), o.mass, o.friction,
                     o.porous, np.round(np.asarray(o.T_world_object, float), 6).tolist()] for o in scene.objects])


def poses_digest(poses: dict) -> str:
    """A hash of the objects' poses (name -> T_world_object 4x4) to 1e-5 m / 1e-5: the settled scene."""
    import numpy as np

    return _digest({name: np.round(np.asarray(T, float), 5).tolist() for name, T in poses.items()})


def plan_call_stats(events: list[dict]) -> dict:
    """The motion planner's own time per call [ms] over the mission's ``plan`` events: count, total,
    mean, median, 90th percentile, maximum."""
    ms = sorted(float(e["ms"]) for e in events if e["event"] == "plan" and e.get("ms") is not None)
    if not ms:
        return {"n": 0, "total": 0.0, "mean": None, "p50": None, "p90": None, "max": None}

    def q(p: float) -> float:
        return round(ms[min(len(ms) - 1, int(p * len(ms)))], 2)

    return {"n": len(ms), "total": round(sum(ms), 2), "mean": round(sum(ms) / len(ms), 2), "p50": q(0.5), "p90": q(0.9),
            "max": round(ms[-1], 2)}


def make_record(run, summary: dict, mission, setup_s: float, run_s: float, load: tuple[float, float]) -> dict:
    """The run's summary (``summary.json``'s fields, executive/metrics.py) extended with what the
    benchmark needs to tabulate it from ``results.jsonl`` alone:

    ``key``, ``repeat``, ``scene_seed``, ``base_seed``, ``scorer``, ``max_attempts``, ``config_digest``;
    ``budget`` (the attempt budget applied); ``actions`` (which of grasp / suction / push the method may
    use); ``event_counts`` (events of ``mission.jsonl`` by kind, for per-call latencies; a perception
    that took up the capture before counts as ``perceive_reused``, one that carried a capture over as
    ``perceive_carried_over``);
    ``plan_call_ms`` (:func:`plan_call_stats`, machine-dependent);
    ``setup_wall_s`` [s] (config, scene, world build and settling, planners, before the mission clock
    starts); ``run_wall_s`` [s] (all of it); ``real_time_factor`` (sim time / mission wall time);
    ``load_avg_1min`` (the machine's 1-minute load average at the start and the end); ``host``.
    :func:`run_one` adds ``scene_digest``, ``settled_digest`` and ``scene_families`` (objects per family).
    """
    if summary["seed"] != run.seed or summary["objects"] != run.objects or summary["method"] != run.method:
        raise RuntimeError(f"summary of {run.key} does not match its run (seed {summary['seed']}, {summary['objects']} objects)")
    m = mission.method
    # Perception steps that took up the capture before (nothing had moved) are counted apart: they cost
    # no sensing or proposals, and the per-call latencies are those of real captures.
    counts = Counter("perceive_reused" if e.get("reused") else "perceive_carried_over" if e.get("carried_over") else e["event"]
                     for e in mission.log.events)
    record = {"key": run.key, **summary}
    record.update({
        "repeat": run.repeat,
        "scene_seed": run.seed,
        "base_seed": run.base_seed,
        "scorer": run.scorer,
        "backend": summary.get("backend", run.backend),
        "max_attempts": run.max_attempts,
        "budget": mission.budget,
        "config_digest": run.config_digest,
        "actions": {"grasp": m.grasp, "suction": m.suction, "push": m.push},
        "event_counts": dict(sorted(counts.items())),
        "plan_call_ms": plan_call_stats(mission.log.events),
        "setup_wall_s": round(setup_s, 2),
        "run_wall_s": round(run_s, 2),
        "real_time_factor": round(summary["sim_time_s"] / summary["wall_time_s"], 3) if summary["wall_time_s"] > 0 else None,
        "load_avg_1min": [round(load[0], 2), round(load[1], 2)],
        "host": socket.gethostname(),
    })
    if record["backend"] != run.backend:
        raise RuntimeError(f"{run.key} ran on backend {record['backend']!r}, asked for {run.backend!r}")
    return record


def safe_run(run) -> tuple[str, dict | None, str | None]:
    """:func:`run_one` that never raises: ``(key, record, None)`` or ``(key, None, error)`` with the
    exception's last line and the innermost frames (a failed run is logged and retried on resume)."""
    try:
        return run.key, run_one(run), None
    except Exception as e:  # a bug in the stack below: keep the sweep going, report it
        tb = traceback.extract_tb(e.__traceback__)[-3:]
        where = " <- ".join(f"{os.path.basename(f.filename)}:{f.lineno} {f.name}" for f in reversed(tb))
        return run.key, None, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''} (at {where})"


def prepare_caches(config_json: str) -> None:
    """Build (or load) the planning caches every Mission needs (IK seed libraries, PlaCo's URDF, the
    never-colliding link pairs, the reachability maps) once, here, so that workers started together
    load them instead of all building them at once."""
    import json

    from executive.config import load_config
    from planning.motion import MotionPlanner
    from planning.reachability import Reachability
    from robot.model import RobotModel
    from robot.world import description_from_config

    cfg = load_config(None, overrides=json.loads(config_json))
    robot = RobotModel(description_from_config(cfg))
    planner = MotionPlanner(cfg, robot)
    for arm in ("left", "right"):
        planner.ik_solver(arm)
    planner.world(None)
    Reachability.load_or_build(robot, cfg)
