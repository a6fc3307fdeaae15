"""Running a sweep: skip the runs already recorded, run the rest on an executor, record each as it ends,
then write the outputs (table, plots, speed report) from ``results.jsonl``."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from executive.bench.plots import plot_rates
from executive.bench.profile import write_profile
from executive.bench.results import (RESULTS_FILE, RUNS_DIR, ResultsFile, append_error, code_version, load_results,
                                     machine_info, read_manifest, write_manifest)
from executive.bench.sweep import BenchSpec
from executive.bench.table import write_table


@dataclass
class SweepReport:
    """What a sweep call did: runs planned, skipped (already recorded), finished now, failed (key, error)."""

    planned: int = 0
    skipped: int = 0
    finished: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    elapsed_s: float = 0.0  # [s] wall time of this call's runs


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Progress:
    """One line per finished run: count, run, its CR / SR and times, elapsed and estimated time left."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.stream = stream if stream is not None else sys.stdout

    def update(self, key: str, record: dict | None, error: str | None) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.t0
        left = elapsed / self.done * (self.total - self.done)
        if record is not None:
            what = (f"CR {100 * record['completion_rate']:.0f} %, SR {100 * record['success_rate']:.0f} % "
                    f"({record['successes']}/{record['attempts']} picks, {record['pushes']} pushes), "
                    f"{record['sim_time_s']:.0f} s sim in {record['run_wall_s']:.0f} s wall")
        else:
            what = f"FAILED: {error}"
        width = len(str(self.total))
        print(f"[{self.done:{width}d}/{self.total}] {key}: {what} | elapsed {_clock(elapsed)}, left ~{_clock(left)}",
              file=self.stream, flush=True)


def run_sweep(spec: BenchSpec, out_dir: str | Path, executor, command: str = "", log: Callable[[str], None] = print,
              progress_stream=None) -> SweepReport:
    """Run the runs of ``spec`` that ``out_dir/results.jsonl`` lacks on ``executor`` (an executor of
    :mod:`executive.bench.executors`, not yet entered), appending each record as its run ends; on the
    way out (also when interrupted) ``results.jsonl`` is rewritten in run-key order and ``bench.json``
    records this session."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = ResultsFile(out)
    results.check_settings(spec.settings)
    runs = spec.runs(out / RUNS_DIR)
    todo = [r for r in runs if not results.done(r.key)]
    report = SweepReport(planned=len(runs), skipped=len(runs) - len(todo))
    manifest = read_manifest(out) or {"settings": spec.settings, "config_overrides": spec.config_json, "sessions": []}
    session = {"command": command, "methods": list(spec.methods), "objects": list(spec.objects), "repeats": spec.repeats,
               "scorers": list(spec.scorers), "code": code_version(), "machine": machine_info(),
               "started": time.strftime("%Y-%m-%dT%H:%M:%S"), "runs_to_do": len(todo)}
    log(f"{len(runs)} runs: {report.skipped} already in {out / RESULTS_FILE}, {len(todo)} to run")
    t0 = time.perf_counter()
    progress = Progress(len(todo), progress_stream)
    try:
        if todo:
            with executor as ex:
                session["executor"] = ex.name
                session["workers"] = ex.workers
                log(f"running on {ex.name} ({ex.workers if ex.workers is not None else '?'} worker(s))")
                for key, record, error in ex.run(todo):
                    if record is not None:
                        results.append(record)
                        report.finished += 1
                    else:
                        append_error(out, key, error or "unknown error")
                        report.failed.append((key, error or "unknown error"))
                    progress.update(key, record, error)
    finally:
        report.elapsed_s = time.perf_counter() - t0
        if results.records:
            results.rewrite_sorted()
        session.update({"finished": time.strftime("%Y-%m-%dT%H:%M:%S"), "elapsed_s": round(report.elapsed_s, 1),
                        "runs_finished": report.finished, "runs_failed": len(report.failed),
                        "interrupted": report.finished + len(report.failed) < len(todo)})
        manifest["sessions"].append(session)
        write_manifest(out, manifest)
    return report


def write_outputs(out_dir: str | Path, profile: bool) -> list[Path]:
    """``table.md``, ``plots/rates.png`` and, with ``profile``, ``profile.json`` / ``profile.md``, all
    from ``out_dir/results.jsonl`` alone; returns the paths written."""
    out = Path(out_dir)
    records = load_results(out / RESULTS_FILE)
    paths = [write_table(records, out)]
    if records:
        paths.append(plot_rates(records, out))
    if profile:
        jpath, mpath, _ = write_profile(records, out)
        paths += [jpath, mpath]
    return paths
