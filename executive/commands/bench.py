"""``pgs bench``: the clearing benchmark (the paper's Table IV protocol) over methods, object counts and repeats.

``pgs bench --out DIR`` runs the sweep (resuming one already in DIR), then writes ``table.md`` and
``plots/rates.png`` (and with ``--profile`` the speed report ``profile.md`` / ``profile.json``) from
``DIR/results.jsonl``; ``--table-only`` only recomputes those from the results. See
:mod:`executive.bench`.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from executive.commands.common import CommandFailed, UsageError, add_common

DEFAULT_METHODS = "pgs,grasp-suction,grasp-only,suction-only"
DEFAULT_OBJECTS = "14,17,20"
MAX_WORKERS = 256


def _int(flag: str, text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"{flag}: {text!r} is not an integer (valid: {low}..{high})") from None
    if not low <= value <= high:
        raise UsageError(f"{flag}: {value} is outside [{low}, {high}]")
    return value


def _list(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def build_spec(args):
    """The :class:`executive.bench.sweep.BenchSpec` of the flags (bad values: one-line UsageError)."""
    from executive.bench.sweep import MAX_OBJECTS, MAX_REPEATS, BenchError, BenchSpec, config_digest
    from executive.config import _merge, _read_yaml, load_config

    objects = tuple(_int("--objects", s, 1, MAX_OBJECTS) for s in _list(args.objects))
    repeats = _int("--repeats", args.repeats, 1, MAX_REPEATS)
    max_attempts = _int("--max-attempts", args.max_attempts, 1, 1000) if args.max_attempts is not None else None
    user = _read_yaml(args.config) if args.config is not None else {}
    backend = args.backend if args.backend is not None else load_config(args.config).robot.backend
    overrides = _merge(user, {"robot": {"backend": backend}, "mission": {"pictures": False}})
    try:
        spec = BenchSpec(methods=_list(args.methods), objects=objects, repeats=repeats, scorers=_list(args.scorer),
                         backend=backend, seed=args.seed, max_attempts=max_attempts,
                         config_json=json.dumps(overrides, sort_keys=True), config_digest="")
    except BenchError as e:
        raise UsageError(str(e)) from None
    cfg = load_config(None, overrides=overrides)  # a bad --config value: ConfigError, one line, exit 2
    if "learned" in spec.scorers:
        from executive.mission import MissionError, make_scorer

        try:
            make_scorer("learned", cfg)
        except MissionError as e:
            raise UsageError(f"--scorer: {e}") from None
    from dataclasses import replace

    return replace(spec, config_digest=config_digest(cfg))


def cmd_bench(args) -> int:
    from executive.bench.results import RESULTS_FILE
    from executive.bench.sweep import BenchError

    out: Path = args.out
    if args.table_only:
        if not (out / RESULTS_FILE).is_file():
            raise UsageError(f"--table-only: {out / RESULTS_FILE} does not exist (run the sweep into --out first)")
        return _report(out, args.profile)

    from executive.bench.executors import make_executor
    from executive.bench.runner import run_sweep

    workers = _int("--workers", args.workers, 1, MAX_WORKERS) if args.workers is not None else 1
    if args.ray is not None and args.workers is not None:
        raise UsageError("--workers and --ray: choose one (Ray runs one task per CPU of the cluster)")
    if args.ray is not None and not args.ray.strip():
        raise UsageError("--ray: needs a cluster address (host:port or ray://host:port) or auto")
    spec = build_spec(args)
    try:
        executor = make_executor(workers, args.ray)
        if workers > 1:
            from executive.bench.worker import prepare_caches

            prepare_caches(spec.config_json)
        report = run_sweep(spec, out, executor, command=shlex.join(["pgs", *sys.argv[1:]]) if sys.argv else "pgs bench")
    except BenchError as e:
        raise UsageError(str(e)) from None
    except KeyboardInterrupt:
        print(f"\ninterrupted; finished runs are in {out / RESULTS_FILE}: run the same command again to resume", file=sys.stderr)
        return 130
    print(f"{report.finished} runs finished in {report.elapsed_s:.0f} s, {report.skipped} skipped (already recorded), "
          f"{len(report.failed)} failed")
    if (out / RESULTS_FILE).is_file():
        _report(out, args.profile)
    if report.failed:
        key, error = report.failed[0]
        raise CommandFailed(f"bench: {len(report.failed)} of {report.planned} runs failed (first: {key}: {error}); "
                            f"see {out / 'errors.jsonl'}; run the same command again to retry them")
    return 0


def _report(out: Path, profile: bool) -> int:
    from executive.bench.runner import write_outputs
    from executive.bench.sweep import BenchError

    try:
        paths = write_outputs(out, profile)
    except BenchError as e:
        raise UsageError(str(e)) from None
    print(paths[0].read_text())
    if profile:
        print(next(p for p in paths if p.name == "profile.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def register(sub) -> None:
    from executive.mission import METHODS, SCORERS

    p = sub.add_parser("bench", help="the clearing benchmark: methods x object counts x repeats (results.jsonl, table.md, plots)")
    p.add_argument("--methods", default=DEFAULT_METHODS, help=f"comma-separated, of {', '.join(METHODS)} (default: all)")
    p.add_argument("--objects", default=DEFAULT_OBJECTS, help="comma-separated object counts per scene (default 14,17,20)")
    p.add_argument("--repeats", default="3", help="scenes per object count (default 3, the paper's)")
    p.add_argument("--scorer", default="analytic", help=f"comma-separated, of {', '.join(SCORERS)} (default analytic)")
    p.add_argument("--backend", default=None, help="arm backend (default: robot.backend of the config, mujoco)")
    p.add_argument("--max-attempts", default=None, help="prehensile-attempt budget of every run (default: 19/22/25 for 14/17/20 objects, else N+5)")
    p.add_argument("--workers", default=None, help=f"local worker processes (default 1: runs in this process; at most {MAX_WORKERS})")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the runs as Ray tasks on the cluster at ADDRESS; 'auto' starts a local one (pip install 'pgs[ray]')")
    p.add_argument("--profile", action="store_true", help="also write the speed report (profile.md, profile.json) and print it")
    p.add_argument("--table-only", action="store_true", help="only recompute table.md and the plots (and --profile) from DIR/results.jsonl")
    add_common(p, out=True, out_required=True)
    p.set_defaults(func=cmd_bench)
