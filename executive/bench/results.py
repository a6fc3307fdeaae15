"""The files of a sweep's output folder and the records in them.

- ``results.jsonl``: one record per finished run (``executive.bench.worker.make_record``: the run's
  ``summary.json`` fields plus the benchmark's), appended and flushed as each run ends, rewritten in
  run-key order when the sweep ends. Everything the table, the plots and the speed report show is
  computed from this file alone.
- ``errors.jsonl``: runs that raised (``key``, ``error``); they are not done and run again on resume.
- ``bench.json``: the sweep's settings, the machine, the code version and the sweep's wall time.
- ``runs/<key>/``: each run's ``mission.jsonl`` and ``summary.json``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path

from executive.bench.sweep import BenchError, sort_key

RESULTS_FILE = "results.jsonl"
ERRORS_FILE = "errors.jsonl"
MANIFEST_FILE = "bench.json"
RUNS_DIR = "runs"

#: Record fields measured on the machine (wall clock, load): they differ between runs of the same
#: seed; every other field is a function of the seed and the settings.
MACHINE_FIELDS = ("wall_time_s", "compute_time_s", "compute_by_stage_s", "mpph_with_compute", "compute_hidden_s", "mpph_pipelined",
                  "plan_call_ms", "setup_wall_s", "run_wall_s", "real_time_factor", "load_avg_1min", "host")
#: Fields every record must have (the table and the profile read them).
REQUIRED_FIELDS = ("key", "method", "scorer", "objects", "repeat", "seed", "scene_seed", "backend", "budget", "actions",
                   "attempts", "successes", "removed", "pushes", "success_rate", "completion_rate", "sim_time_s",
                   "wall_time_s", "mpph_sim", "mpph_with_compute", "compute_time_s", "compute_by_stage_s", "event_counts")


def deterministic_view(record: dict) -> dict:
    """``record`` without its :data:`MACHINE_FIELDS` (what identical seeds must reproduce)."""
    return {k: v for k, v in record.items() if k not in MACHINE_FIELDS}


def sort_records(records: list[dict]) -> list[dict]:
    return sorted(records, key=sort_key)


def load_results(path: str | Path) -> list[dict]:
    """The records of a ``results.jsonl``, in run-key order. A last line cut short (a sweep killed while
    writing) is left out; any other unreadable line raises :class:`BenchError` naming it."""
    path = Path(path)
    if not path.is_file():
        raise BenchError(f"{path}: no such results file (run the sweep first)")
    text = path.read_text()
    lines = text.splitlines()
    records: dict[str, dict] = {}
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as e:
            if i == len(lines) and not text.endswith("\n"):
                break  # cut short by an interrupted write
            raise BenchError(f"{path}:{i}: not a JSON line ({e.msg})") from None
        if not isinstance(record, dict):
            raise BenchError(f"{path}:{i}: not a JSON object")
        missing = [k for k in REQUIRED_FIELDS if k not in record]
        if missing:
            raise BenchError(f"{path}:{i}: record lacks {', '.join(missing)}")
        records[record["key"]] = record  # a run recorded twice: the later record wins
    return sort_records(list(records.values()))


class ResultsFile:
    """``results.jsonl`` of an output folder: what is done, appending a record, the final sorted rewrite."""

    def __init__(self, out_dir: str | Path):
        self.path = Path(out_dir) / RESULTS_FILE
        self.records: dict[str, dict] = {r["key"]: r for r in load_results(self.path)} if self.path.is_file() else {}

    def check_settings(self, settings: dict) -> None:
        """Every record must share the sweep's ``settings`` (backend, base seed, budget, config digest)."""
        for r in self.records.values():
            for k, v in settings.items():
                if r.get(k) != v:
                    raise BenchError(f"--out: {self.path} holds runs with {k} {r.get(k)!r}, this sweep has {v!r} "
                                     "(use another --out, or the same settings to resume)")

    def done(self, key: str) -> bool:
        return key in self.records

    def append(self, record: dict) -> None:
        self.records[record["key"]] = record
        text = self.path.read_text() if self.path.is_file() else ""
        with self.path.open("a") as f:
            if text and not text.endswith("\n"):  # drop a line an interrupted write left cut short
                f.truncate(text.rfind("\n") + 1)
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def rewrite_sorted(self) -> None:
        tmp = self.path.with_suffix(".jsonl.tmp")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in sort_records(list(self.records.values()))))
        os.replace(tmp, self.path)


def append_error(out_dir: str | Path, key: str, error: str) -> None:
    with (Path(out_dir) / ERRORS_FILE).open("a") as f:
        f.write(json.dumps({"key": key, "error": error, "time": time.strftime("%Y-%m-%dT%H:%M:%S")}) + "\n")


#: The CPU's vector extensions a sweep records (``simd`` in ``bench.json``): numpy, MuJoCo and the
#: planners pick their kernels by them, so two machines with the same model name but another set give
#: floating-point results that differ in the last bits, and missions that part from there.
SIMD_FLAGS = ("avx512f", "avx2", "fma", "avx", "sse4_2", "neon", "asimd")


def machine_info() -> dict:
    """The machine a sweep ran on: CPU model, vector extensions (``simd``) and count, memory, OS,
    Python, load average."""
    cpu, flags = None, None  # those of the first processor listed
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = (part.strip() for part in line.partition(":"))
            if key == "model name" and cpu is None:
                cpu = value
            elif key in ("flags", "Features") and flags is None:
                flags = set(value.split())
    except OSError:
        pass
    cpu, flags = cpu or platform.processor() or platform.machine(), flags or set()
    mem_gib = None
    try:
        mem_gib = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError, AttributeError):
        pass
    return {"host": platform.node(), "cpu": cpu, "simd": [f for f in SIMD_FLAGS if f in flags], "cpu_count": os.cpu_count(),
            "memory_gib": mem_gib,
            "os": f"{platform.system()} {platform.release()}", "python": platform.python_version(),
            "load_avg": [round(x, 2) for x in os.getloadavg()]}


def code_version() -> str | None:
    """``git describe`` of the PGS checkout this runs from (``-dirty`` with local changes), if any."""
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def write_manifest(out_dir: str | Path, manifest: dict) -> Path:
    path = Path(out_dir) / MANIFEST_FILE
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path


def read_manifest(out_dir: str | Path) -> dict | None:
    path = Path(out_dir) / MANIFEST_FILE
    return json.loads(path.read_text()) if path.is_file() else None
