"""``pgs clear``, ``pgs tick`` and ``pgs tree``: run a clearing mission, tick it stepwise, draw its tree."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from executive.commands.common import UsageError, add_common, config_from_args
from executive.mission import METHODS, SCORERS, SHOWN_KEYS, Mission, MissionError

ACTION_MARK = {True: "ok", False: "failed"}


def _mission_args(p) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--objects", type=int, default=None, help="random scene with N objects (default: the config's, 14)")
    src.add_argument("--scene", type=Path, default=None, help="a scene YAML file")
    p.add_argument("--method", default="pgs", help=f"one of {', '.join(METHODS)} (default pgs)")
    p.add_argument("--backend", default=None, help="arm backend (default: robot.backend of the config)")
    p.add_argument("--scorer", default="analytic", help=f"one of {', '.join(SCORERS)} (default analytic)")
    p.add_argument("--model", type=Path, default=None, help="learned scorer weights directory (default: the shipped ones)")
    p.add_argument("--max-attempts", type=int, default=None, help="prehensile-attempt budget (default: 19/22/25 for 14/17/20 objects, else N+5)")
    p.add_argument("--video", type=Path, default=None, help="record the mission to this .mp4")


def build_mission(args) -> Mission:
    from robot.scene import load_scene, random_scene

    overrides = {}
    if args.backend is not None:
        overrides = {"robot": {"backend": args.backend}}
    from executive.config import load_config

    cfg = load_config(args.config, overrides=overrides) if overrides else config_from_args(args)
    if args.method not in METHODS:
        raise UsageError(f"--method: {args.method!r} is not valid (valid: {', '.join(METHODS)})")
    if args.scorer not in SCORERS:
        raise UsageError(f"--scorer: {args.scorer!r} is not valid (valid: {', '.join(SCORERS)})")
    if args.max_attempts is not None and args.max_attempts < 1:
        raise UsageError(f"--max-attempts: must be at least 1, got {args.max_attempts}")
    if args.video is not None and args.video.suffix.lower() != ".mp4":
        raise UsageError(f"--video: {args.video} must be an .mp4 file")
    if args.scene is not None:
        scene = load_scene(args.scene, cfg)
    else:
        n = cfg.scene.objects if args.objects is None else args.objects
        if not 1 <= n <= 60:
            raise UsageError(f"--objects: must be in [1, 60], got {n}")
        scene = random_scene(n, np.random.default_rng(args.seed), cfg)
    try:
        return Mission(cfg, scene, seed=args.seed, method=args.method, scorer=args.scorer, max_attempts=args.max_attempts,
                       out_dir=args.out, video=args.video, model_dir=args.model)
    except MissionError as e:
        raise UsageError(str(e)) from None


def progress_printer(mission: Mission, stream=None):
    """One terminal line per notable event: time, objects left, attempts, the current action."""

    def show(e: dict) -> None:
        kind = e["event"]
        head = f"[{e['t_sim']:7.1f} s sim | {e['t_wall']:6.1f} s wall]"
        state = f"objects left {mission.blackboard.get('/mission/objects_left')}, attempts {mission.attempts}/{mission.budget}"
        if kind == "select" and e.get("action"):
            line = f"{e['action']} with the {e['arm']} arm (score {e['score']:.2f}, {e['candidates']} tried)"
        elif kind == "attempt":
            line = f"{e['action']} {ACTION_MARK[e['success']]}" + (f" ({e['object']})" if e.get("object") else "")
        elif kind == "push":
            line = f"push with the {e['arm']} arm, object moved {e['moved_m'] * 100:.1f} cm"
        elif kind == "give_up":
            line = f"gave up an object: {e['reason']}"
        elif kind == "end":
            line = f"mission over: {e['reason']}; removed {e['removed']}"
        else:
            return
        print(f"{head} {state} | {line}", file=stream or sys.stdout, flush=True)

    return show


def cmd_clear(args) -> int:
    mission = build_mission(args)
    mission.log.listeners.append(progress_printer(mission))
    summary = mission.run()
    print(json.dumps(summary, indent=2))
    if args.out is not None:
        print(f"wrote {args.out / 'mission.jsonl'} and {args.out / 'summary.json'}")
    return 0


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def cmd_tick(args) -> int:
    from behaviors.tree import status_tree

    if args.steps is not None and args.steps < 1:
        raise UsageError(f"--steps: must be at least 1, got {args.steps}")
    if args.until is not None:
        from behaviors.leaves import MissionLeafFactory
        from behaviors.tree import create_mission_tree

        method = METHODS.get(args.method, METHODS["pgs"])
        names = [b.name for b in create_mission_tree(MissionLeafFactory(None), push=method.push).iterate()]
        if args.until not in names:
            raise UsageError(f"--until: no node {args.until!r} in the tree (valid: {', '.join(dict.fromkeys(names))})")
    mission = build_mission(args)
    steps = args.steps if args.steps is not None else (None if args.until or args.interactive else 1)
    before = {k: mission.blackboard.get(k) for k in SHOWN_KEYS}
    n = 0
    try:
        while not mission.done:
            if args.interactive:
                try:
                    if input("[Enter] tick, q quit > ").strip().lower() == "q":
                        break
                except EOFError:
                    break
            mission.tick(lockstep=True)
            n += 1
            print(f"--- tick {n}  (sim {mission.backend.time_s:.3f} s)")
            print(status_tree(mission.tree, mission.snapshot.visited, mission.snapshot.previously_visited))
            now = {k: mission.blackboard.get(k) for k in SHOWN_KEYS}
            changed = {k: v for k, v in now.items() if v != before[k]}
            for k, v in changed.items():
                print(f"  {k}: {_short(before[k])} -> {_short(v)}")
            before = now
            if args.until is not None:
                node = next(b for b in mission.tree.iterate() if b.name == args.until)
                if node.id in mission.snapshot.visited:
                    print(f"reached {args.until}: {node.status.value}")
                    break
            if steps is not None and n >= steps:
                break
    finally:
        summary = mission.close()
    print(json.dumps(summary))
    return 0


def cmd_tree(args) -> int:
    from behaviors.leaves import MissionLeafFactory
    from behaviors.render import render_tree
    from behaviors.tree import create_mission_tree

    if args.method not in METHODS:
        raise UsageError(f"--method: {args.method!r} is not valid (valid: {', '.join(METHODS)})")
    root = create_mission_tree(MissionLeafFactory(None), push=METHODS[args.method].push)
    for path in render_tree(root, args.render):
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("clear", help="run a clearing mission (mission.jsonl, summary.json, pictures)")
    _mission_args(p)
    add_common(p, out=True, out_required=True)
    p.set_defaults(func=cmd_clear)

    p = sub.add_parser("tick", help="the clearing mission ticked stepwise, the simulator in lockstep")
    _mission_args(p)
    p.add_argument("--steps", type=int, default=None, help="ticks to run (default 1, or until --until)")
    p.add_argument("--interactive", action="store_true", help="press Enter for each tick (q quits)")
    p.add_argument("--until", default=None, help="tick until this node of the tree is ticked")
    add_common(p, out=True, out_required=True)
    p.set_defaults(func=cmd_tick)

    p = sub.add_parser("tree", help="draw the mission's behavior tree (dot, png, svg)")
    p.add_argument("--render", type=Path, required=True, help="output directory")
    p.add_argument("--method", default="pgs", help=f"one of {', '.join(METHODS)}")
    add_common(p)
    p.set_defaults(func=cmd_tree)
