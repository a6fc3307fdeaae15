"""On-disk caches of precomputed planning data (seed libraries, reachability maps).

A cache file's name carries a hash of everything its content depends on (the robot model's URDF
digest, the relevant config sections, a format version), so a changed model or config never reads a
stale file: it builds a new one. Files live under ``robot.model.cache_dir() / "planning"``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from executive.config import to_dict
from robot.model import cache_dir


def content_hash(*parts) -> str:
    """A short stable hash of plain data and config dataclasses."""
    blob = json.dumps([to_dict(p) for p in parts], sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def planning_cache_path(name: str) -> Path:
    path = cache_dir() / "planning" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def load_or_build_npz(path: Path, build: Callable[[], dict[str, np.ndarray]], what: str = "") -> dict[str, np.ndarray]:
    """The arrays stored at ``path``, or ``build()``'s, written atomically there first. A build (a
    minute or more: the first run with a new table, robot or planning config) is announced on a
    terminal's stderr as ``what``."""
    if path.exists():
        try:
            with np.load(path) as f:
                return {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError):
            pass  # a broken file is rebuilt
    tell = bool(what) and sys.stderr.isatty()
    if tell:
        print(f"pgs: building {what} (once for this robot and config; cached in {path.parent}) ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    arrays = build()
    if tell:
        print(f"pgs: built {what} in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, delete=False, suffix=".tmp.npz") as f:
        np.savez_compressed(f, **arrays)
    os.replace(f.name, path)
    return arrays
