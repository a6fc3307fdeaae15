"""What a benchmark sweep runs: its options (:class:`BenchSpec`), its runs (:class:`RunSpec`) and their seeds.

The paper's protocol (Table IV): 14, 17 or 20 objects per scene, 3 repeats per method and object count,
the prehensile-attempt budget 19 / 22 / 25 (``mission.attempt_budgets``, applied by the Mission) and at
most 2 pushes per object (``mission.max_pushes_per_object``). Repeat ``r`` of object count ``n`` is one
random scene, drawn from :func:`run_seed` ``(seed, n, r)``; every method and scorer clears that same
scene, with the same mission seed, so methods are compared on identical scenes. A run is reproduced
alone by ``pgs clear --objects n --seed <its seed> --method <method>``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: The paper's object counts and repeats per method and object count.
PAPER_OBJECTS = (14, 17, 20)
PAPER_REPEATS = 3
MAX_OBJECTS = 60  # robot.scene.MAX_OBJECTS
MAX_REPEATS = 1000


class BenchError(ValueError):
    """Bad benchmark options or files; the message is one line naming the option and the valid choices."""


def run_seed(base_seed: int, objects: int, repeat: int) -> int:
    """The seed of repeat ``repeat`` (1-based) with ``objects`` objects in a sweep seeded ``base_seed``:
    a 31-bit integer from NumPy's SeedSequence, the same on every machine and for every method."""
    state = np.random.SeedSequence([int(base_seed) & 0xFFFFFFFF, int(objects), int(repeat)]).generate_state(1, np.uint32)
    return int(state[0]) & 0x7FFFFFFF


def config_digest(cfg) -> str:
    """A short hash of an effective :class:`executive.config.PgsConfig` (runs of one sweep share it)."""
    from executive.config import dump_config

    return hashlib.sha256(dump_config(cfg).encode()).hexdigest()[:12]


@dataclass(frozen=True)
class RunSpec:
    """One run: a method and scorer clearing the scene of repeat ``repeat`` with ``objects`` objects.

    ``config_json`` is the config the worker builds (JSON of the overrides of the shipped defaults: the
    user's ``--config`` file and the benchmark's own settings), so a run carries everything it needs to
    a remote worker. ``log_dir``: where the run's ``mission.jsonl`` and ``summary.json`` go (None: none).
    """

    method: str
    scorer: str
    objects: int
    repeat: int  # 1-based
    base_seed: int
    seed: int  # the scene seed and the mission seed (run_seed of base_seed, objects, repeat)
    backend: str
    max_attempts: int | None  # None: the protocol's budget for the object count
    config_json: str
    config_digest: str
    log_dir: str | None = None

    @property
    def key(self) -> str:
        """The run's identity in ``results.jsonl`` (object count, repeat, method, scorer)."""
        return run_key(self.objects, self.repeat, self.method, self.scorer)

    @property
    def settings(self) -> dict:
        """What must agree between runs of one results file (see :meth:`BenchSpec.settings`)."""
        return {"backend": self.backend, "base_seed": self.base_seed, "max_attempts": self.max_attempts,
                "config_digest": self.config_digest}

    def describe(self) -> str:
        return f"{self.objects} objects, repeat {self.repeat}, {self.method} ({self.scorer})"


def run_key(objects: int, repeat: int, method: str, scorer: str) -> str:
    return f"n{int(objects):02d}-r{int(repeat)}-{method}-{scorer}"


def sort_key(record_or_run) -> tuple:
    """Runs and records in a fixed order: object count, repeat, method (Table IV's order), scorer."""
    from executive.mission import METHODS, SCORERS

    get = (lambda k: record_or_run[k]) if isinstance(record_or_run, dict) else (lambda k: getattr(record_or_run, k))
    method, scorer = get("method"), get("scorer")
    m = list(METHODS).index(method) if method in METHODS else len(METHODS)
    s = list(SCORERS).index(scorer) if scorer in SCORERS else len(SCORERS)
    return (int(get("objects")), int(get("repeat")), m, method, s, scorer)


def _choices(flag: str, values: tuple, valid: tuple) -> None:
    if not values:
        raise BenchError(f"{flag}: needs at least one value (valid: {', '.join(map(str, valid))})")
    for v in values:
        if v not in valid:
            raise BenchError(f"{flag}: {v!r} is not valid (valid: {', '.join(map(str, valid))})")
    dup = sorted({v for v in values if values.count(v) > 1})
    if dup:
        raise BenchError(f"{flag}: {', '.join(map(str, dup))} given twice")


@dataclass(frozen=True)
class BenchSpec:
    """The options of a sweep, validated when built (messages name the ``pgs bench`` flag).

    Args:
        methods: keys of :data:`executive.mission.METHODS`.
        objects: object counts per scene, each in [1, 60].
        repeats: scenes per object count (the paper: 3).
        scorers: keys of :data:`executive.mission.SCORERS`.
        backend: an arm backend name (``robot.backends.registry``).
        seed: the base seed every run's seed is derived from.
        max_attempts: prehensile-attempt budget of every run (None: the protocol's 19 / 22 / 25).
        config_json: JSON of the config overrides every worker applies to the shipped defaults.
        config_digest: :func:`config_digest` of the effective config.
    """

    methods: tuple[str, ...]
    objects: tuple[int, ...]
    repeats: int
    scorers: tuple[str, ...]
    backend: str
    seed: int
    max_attempts: int | None
    config_json: str
    config_digest: str

    def __post_init__(self):
        from executive.mission import METHODS, SCORERS
        from robot.backends.registry import backend_names

        _choices("--methods", self.methods, tuple(METHODS))
        _choices("--scorer", self.scorers, SCORERS)
        if not self.objects:
            raise BenchError(f"--objects: needs at least one count in [1, {MAX_OBJECTS}]")
        for n in self.objects:
            if not 1 <= n <= MAX_OBJECTS:
                raise BenchError(f"--objects: {n} is outside [1, {MAX_OBJECTS}]")
        if len(set(self.objects)) != len(self.objects):
            raise BenchError("--objects: a count is given twice")
        if not 1 <= self.repeats <= MAX_REPEATS:
            raise BenchError(f"--repeats: {self.repeats} is outside [1, {MAX_REPEATS}]")
        names = backend_names()
        if self.backend not in names:
            raise BenchError(f"--backend: {self.backend!r} is not valid (valid: {', '.join(names)})")
        if self.max_attempts is not None and not 1 <= self.max_attempts <= 1000:
            raise BenchError(f"--max-attempts: {self.max_attempts} is outside [1, 1000]")
        json.loads(self.config_json)  # a bug if not JSON

    @property
    def settings(self) -> dict:
        """The settings every run of one ``results.jsonl`` shares: a sweep resumed or extended in the
        same output folder must use the same ones (methods, object counts and repeats may grow)."""
        return {"backend": self.backend, "base_seed": self.seed, "max_attempts": self.max_attempts,
                "config_digest": self.config_digest}

    def runs(self, log_root: str | Path | None = None) -> list[RunSpec]:
        """Every run of the sweep, in :func:`sort_key` order; logs under ``log_root/<run key>/``."""
        out = []
        for n in self.objects:
            for r in range(1, self.repeats + 1):
                seed = run_seed(self.seed, n, r)
                for method in self.methods:
                    for scorer in self.scorers:
                        key = run_key(n, r, method, scorer)
                        out.append(RunSpec(method, scorer, n, r, self.seed, seed, self.backend, self.max_attempts,
                                           self.config_json, self.config_digest,
                                           str(Path(log_root) / key) if log_root is not None else None))
        return sorted(out, key=sort_key)
