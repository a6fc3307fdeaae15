"""``table.md``: the clearing results laid out like the paper's Table IV, from ``results.jsonl`` alone.

Rows are methods (and scorers, when a sweep has several); columns say which actions the method may
use (Grasp / Suction / Push), then SR and CR in percent, MPPH (successful picks per hour of simulated
time, without and with the compute time, and with only the compute a real robot would wait for:
``mpph_pipelined``, see ``executive.mission.ComputeOverlap``) and the mean simulated time per successful
pick. One table
per object count and one over all runs; each figure is the mean over runs (one scene each) ± the
sample standard deviation. The paper's real-robot figures and the targets of the benchmark issue follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from executive.bench.stats import Stat, fmt

TABLE_FILE = "table.md"
#: Row order of the table: the paper's (single-mode methods first, tri-mode PGS last).
ROW_ORDER = ("grasp-only", "suction-only", "grasp-suction", "pgs")
METHOD_LABELS = {"grasp-only": "grasp only", "suction-only": "suction only", "grasp-suction": "grasp + suction",
                 "pgs": "PGS (tri-mode)"}
#: The paper's Table IV (real YuMi, 14/17/20 objects, 3 runs each): (method, grasp, suction, push, SR %, CR %).
PAPER_TABLE_IV = (
    ("GPR (best grasp only)", True, False, False, 58.8, 63.4),
    ("SuctionNet (best suction only)", False, True, False, 62.5, 69.5),
    ("DexNet 4.0 (best grasp + suction)", True, True, False, 82.3, 86.4),
    ("PGS", True, True, True, 89.6, 96.2),
)
#: Targets of the benchmark issue (MuJoCo backend, 3 repeats x 14/17/20 objects), for method pgs.
TARGET_CR = 0.97
TARGET_SR = 0.90
TARGET_MPPH_WITH_COMPUTE = 600.0


@dataclass(frozen=True)
class Row:
    """One method (and scorer) over the runs of one object count (``objects`` None: all runs)."""

    method: str
    scorer: str
    actions: dict
    objects: int | None
    runs: int
    budgets: tuple[int, ...]
    sr: Stat
    cr: Stat
    mpph_sim: Stat
    mpph_with_compute: Stat
    mpph_pipelined: Stat | None
    sim_s_per_pick: Stat | None
    pushes: Stat

    def label(self, with_scorer: bool) -> str:
        name = METHOD_LABELS.get(self.method, self.method)
        return f"{name} [{self.scorer}]" if with_scorer else name


def _row_order(method: str, scorer: str) -> tuple:
    return (ROW_ORDER.index(method) if method in ROW_ORDER else len(ROW_ORDER), method, scorer)


def make_row(records: list[dict], objects: int | None) -> Row:
    first = records[0]
    return Row(
        method=first["method"], scorer=first["scorer"], actions=dict(first["actions"]), objects=objects,
        runs=len(records), budgets=tuple(sorted({int(r["budget"]) for r in records})),
        sr=Stat.of(r["success_rate"] for r in records), cr=Stat.of(r["completion_rate"] for r in records),
        mpph_sim=Stat.of(r["mpph_sim"] for r in records),
        mpph_with_compute=Stat.of(r["mpph_with_compute"] for r in records),
        mpph_pipelined=Stat.of(r.get("mpph_pipelined") for r in records),  # records before it have none
        sim_s_per_pick=Stat.of(r["sim_time_s"] / r["successes"] if r["successes"] else None for r in records),
        pushes=Stat.of(r["pushes"] for r in records),
    )


def group(records: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """Records by (method, scorer), in table order."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        groups.setdefault((r["method"], r["scorer"]), []).append(r)
    return dict(sorted(groups.items(), key=lambda kv: _row_order(*kv[0])))


def aggregate(records: list[dict]) -> dict[int | None, list[Row]]:
    """Rows per object count (ascending) and over all runs (key None)."""
    out: dict[int | None, list[Row]] = {}
    for n in sorted({int(r["objects"]) for r in records}):
        out[n] = [make_row(rs, n) for rs in group([r for r in records if int(r["objects"]) == n]).values()]
    out[None] = [make_row(rs, None) for rs in group(records).values()]
    return out


def _yes(flag: bool) -> str:
    return "Yes" if flag else "No"


HEADER = ("| Method | Grasp | Suction | Push | SR (%) | CR (%) | MPPH (sim) | MPPH (sim + compute) | MPPH (pipelined) | sim s / pick | pushes | runs |\n"
          "|---|:-:|:-:|:-:|--:|--:|--:|--:|--:|--:|--:|--:|")


def _table(rows: list[Row], with_scorer: bool) -> str:
    lines = [HEADER]
    for r in rows:
        lines.append(f"| {r.label(with_scorer)} | {_yes(r.actions['grasp'])} | {_yes(r.actions['suction'])} | "
                     f"{_yes(r.actions['push'])} | {fmt(r.sr, 100)} | {fmt(r.cr, 100)} | {fmt(r.mpph_sim, digits=0)} | "
                     f"{fmt(r.mpph_with_compute, digits=0)} | {fmt(r.mpph_pipelined, digits=0, of=r.runs)} | "
                     f"{fmt(r.sim_s_per_pick, of=r.runs)} | {fmt(r.pushes)} | {r.runs} |")
    return "\n".join(lines)


def _targets(overall: list[Row]) -> list[str]:
    by_method = {r.method: r for r in overall}
    lines = []
    pgs = by_method.get("pgs")
    if pgs is not None:
        def mark(ok: bool) -> str:
            return "met" if ok else "not met"

        lines.append(f"- PGS mean CR {pgs.cr.mean * 100:.1f} % (target >= {TARGET_CR * 100:.0f} %: "
                     f"{mark(pgs.cr.mean >= TARGET_CR)}), mean SR {pgs.sr.mean * 100:.1f} % "
                     f"(target >= {TARGET_SR * 100:.0f} %: {mark(pgs.sr.mean >= TARGET_SR)}), "
                     f"mean MPPH with compute {pgs.mpph_with_compute.mean:.0f} "
                     f"(target >= {TARGET_MPPH_WITH_COMPUTE:.0f}: {mark(pgs.mpph_with_compute.mean >= TARGET_MPPH_WITH_COMPUTE)})"
                     + (f"; pipelined (the compute a real robot would wait for) {pgs.mpph_pipelined.mean:.0f}"
                        if pgs.mpph_pipelined is not None else ""))
    singles = [by_method[m] for m in ("grasp-only", "suction-only") if m in by_method]
    if pgs is not None and "grasp-suction" in by_method and singles:
        gs = by_method["grasp-suction"]
        best_single = max(r.cr.mean for r in singles)
        ok = pgs.cr.mean > gs.cr.mean > best_single
        lines.append(f"- The paper's ordering on mean CR, PGS > grasp + suction > the single-mode methods: "
                     f"{pgs.cr.mean * 100:.1f} > {gs.cr.mean * 100:.1f} > {best_single * 100:.1f} %: {'holds' if ok else 'does not hold'}")
    return lines


def render_table(records: list[dict]) -> str:
    """The text of ``table.md`` for ``records`` (the lines of ``results.jsonl``)."""
    if not records:
        return "# Clearing benchmark\n\nNo runs recorded yet.\n"
    rows = aggregate(records)
    with_scorer = len({r["scorer"] for r in records}) > 1
    backends = sorted({r["backend"] for r in records})
    scorers = sorted({r["scorer"] for r in records})
    seeds = sorted({int(r["base_seed"]) for r in records if "base_seed" in r})
    out = ["# Clearing benchmark (the paper's Table IV protocol, in simulation)", "",
           f"{len(records)} runs; backend {', '.join(backends)}; scorer {', '.join(scorers)}; base seed "
           f"{', '.join(map(str, seeds)) or '?'}. Each figure: mean over runs ± sample standard deviation; one random "
           "scene per object count and repeat, the same scene for every method. SR = successful prehensile picks / "
           "prehensile attempts, CR = objects removed / objects, MPPH = successful picks per hour of simulated time "
           "(\"sim + compute\" adds the wall time of sensing, proposals, selection and planning, measured on the "
           "machine that ran the sweep); sim s / pick = simulated time per successful pick.", ""]
    for n, table_rows in rows.items():
        if n is None:
            continue
        budgets = sorted({b for r in table_rows for b in r.budgets})
        out += [f"## {n} objects (prehensile-attempt budget {', '.join(map(str, budgets))})", "", _table(table_rows, with_scorer), ""]
    counts = ", ".join(str(n) for n in rows if n is not None)
    out += [f"## All runs ({counts} objects)", "", _table(rows[None], with_scorer), ""]
    targets = _targets(rows[None])
    if targets:
        out += ["## Against the benchmark's targets", ""] + targets + [""]
    out += ["## The paper's Table IV (real YuMi; for comparison, not the same objects or robot)", "",
            "| Method | Grasp | Suction | Push | SR (%) | CR (%) |", "|---|:-:|:-:|:-:|--:|--:|"]
    out += [f"| {name} | {_yes(g)} | {_yes(s)} | {_yes(p)} | {sr:.1f} | {cr:.1f} |" for name, g, s, p, sr, cr in PAPER_TABLE_IV]
    return "\n".join(out) + "\n"


def write_table(records: list[dict], out_dir: str | Path) -> Path:
    path = Path(out_dir) / TABLE_FILE
    path.write_text(render_table(records))
    return path
