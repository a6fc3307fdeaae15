"""The speed report (``pgs bench --profile``): where a clearing mission's time goes, from ``results.jsonl``.

Per method (and over all runs), pooled over the runs:

- per-stage latency of the compute, in wall time on the machine that ran the sweep (the Mission books
  each compute job to a stage, ``summary["compute_by_stage_s"]``): sensing and proposals per
  perception step (``perceive`` events), selection and IK per selection (``select`` events), planning
  and timing per executed action (prehensile attempts + pushes); the motion planner's own time per
  call (``plan`` events);
- execution in simulated time: per executed action and per successful pick;
- the real-time factor (simulated time / the mission's wall time: above 1 is faster than real time)
  and the compute share of (simulated time + compute time);
- MPPH (successful picks per hour) in simulated time, without and with the compute time.
"""

from __future__ import annotations

import json
from pathlib import Path

from executive.bench.stats import Stat, fmt
from executive.bench.table import METHOD_LABELS, group
from executive.metrics import mpph

PROFILE_JSON = "profile.json"
PROFILE_MD = "profile.md"
#: Stages of the Mission's compute (executive.mission.STAGES), what each is, and what a call of it is.
STAGES = (
    ("sensing", "sensing (depth capture, settle check, cloud)", "perceive"),
    ("proposals", "proposals (segmentation, grasp / suction / push)", "perceive"),
    ("selection", "selection and IK (ranking, reachability, IK + plan of candidates)", "select"),
    ("planning", "planning and timing (the chosen action's motions)", "action"),
    ("other", "other compute", "action"),
)
CALL_NAMES = {"perceive": "perception step", "select": "selection", "action": "executed action"}


def _group_report(records: list[dict]) -> dict:
    sim = sum(r["sim_time_s"] for r in records)
    wall = sum(r["wall_time_s"] for r in records)
    compute = sum(r["compute_time_s"] for r in records)
    hidden = sum(r.get("compute_hidden_s", 0.0) for r in records)  # records before it have none
    successes = sum(r["successes"] for r in records)
    calls = {"perceive": sum(r["event_counts"].get("perceive", 0) for r in records),
             "select": sum(r["event_counts"].get("select", 0) for r in records),
             "action": sum(r["attempts"] + r["pushes"] for r in records)}
    stages = {}
    for name, _, call in STAGES:
        total = sum(r["compute_by_stage_s"].get(name, 0.0) for r in records)
        stages[name] = {"total_s": round(total, 3), "calls": calls[call], "per": CALL_NAMES[call],
                        "ms_per_call": round(1000.0 * total / calls[call], 1) if calls[call] else None,
                        "s_per_pick": round(total / successes, 3) if successes else None}
    plan_n = sum(r.get("plan_call_ms", {}).get("n", 0) for r in records)
    plan_total = sum(r.get("plan_call_ms", {}).get("total", 0.0) for r in records)
    plan_max = max((r.get("plan_call_ms", {}).get("max") or 0.0 for r in records), default=0.0)
    return {
        "runs": len(records),
        "sim_time_s": round(sim, 2),
        "mission_wall_time_s": round(wall, 2),
        "compute_time_s": round(compute, 2),
        "compute_hidden_s": round(hidden, 2),
        "setup_wall_s": round(sum(r.get("setup_wall_s", 0.0) for r in records), 2),
        "successes": successes,
        "calls": calls,
        "stages": stages,
        "planner_call_ms": {"n": plan_n, "mean": round(plan_total / plan_n, 1) if plan_n else None, "max": plan_max},
        "execution_sim_s_per_action": round(sim / calls["action"], 2) if calls["action"] else None,
        "execution_sim_s_per_pick": round(sim / successes, 2) if successes else None,
        "compute_s_per_pick": round(compute / successes, 2) if successes else None,
        "real_time_factor": round(sim / wall, 3) if wall > 0 else None,
        "real_time_factor_runs": (s.as_dict() if (s := Stat.of(r.get("real_time_factor") for r in records)) else None),
        "compute_share": round(compute / (sim + compute), 3) if sim + compute > 0 else None,
        "mpph_sim": mpph(successes, sim),
        "mpph_with_compute": mpph(successes, sim + compute),
        "mpph_pipelined": mpph(successes, sim + compute - hidden),
        "load_avg_1min": (s.as_dict() if (s := Stat.of(x for r in records for x in r.get("load_avg_1min", []))) else None),
    }


def speed_report(records: list[dict]) -> dict:
    """``profile.json``: the report per method and scorer (``by_method``) and over all runs (``all``)."""
    by = {}
    for (method, scorer), rs in group(records).items():
        by[f"{method} [{scorer}]"] = {"method": method, "scorer": scorer, **_group_report(rs)}
    return {"runs": len(records), "backends": sorted({r["backend"] for r in records}),
            "hosts": sorted({r.get("host", "?") for r in records}), "by_method": by, "all": _group_report(records) if records else None}


def _v(x, digits: int = 1, unit: str = "") -> str:
    return "—" if x is None else f"{x:.{digits}f}{unit}"


def render_profile(report: dict) -> str:
    """``profile.md`` (also what ``pgs bench --profile`` prints)."""
    if not report["runs"]:
        return "# Speed report\n\nNo runs recorded yet.\n"
    groups = list(report["by_method"].items()) + [("all runs", report["all"])]
    with_scorer = len({g["scorer"] for _, g in report["by_method"].items()}) > 1

    def name(key: str, g: dict) -> str:
        if "method" not in g:
            return key
        label = METHOD_LABELS.get(g["method"], g["method"])
        return f"{label} [{g['scorer']}]" if with_scorer else label

    load = report["all"]["load_avg_1min"]
    out = ["# Speed report", "",
           f"{report['runs']} runs; backend {', '.join(report['backends'])}; host {', '.join(report['hosts'])}. "
           "Compute latencies are wall time on that machine" +
           (f" (1-minute load average {load['mean']:.1f} on average, {load['max']:.1f} at most, while the runs ran)" if load else "") +
           "; execution is simulated time. Pooled over the runs of each row.", "",
           "## Per-stage latency", "",
           "| Method | sensing [ms / perception step] | proposals [ms / perception step] | selection and IK [ms / selection] | "
           "planning and timing [ms / action] | planner [ms / call] | execution [sim s / action] | execution [sim s / pick] |",
           "|---|--:|--:|--:|--:|--:|--:|--:|"]
    for key, g in groups:
        st = g["stages"]
        out.append(f"| {name(key, g)} | {_v(st['sensing']['ms_per_call'], 0)} | {_v(st['proposals']['ms_per_call'], 0)} | "
                   f"{_v(st['selection']['ms_per_call'], 0)} | {_v(st['planning']['ms_per_call'], 0)} | "
                   f"{_v(g['planner_call_ms']['mean'], 1)} | {_v(g['execution_sim_s_per_action'], 2)} | {_v(g['execution_sim_s_per_pick'], 2)} |")
    out += ["", "## Per successful pick, real-time factor, MPPH", "",
            "| Method | sensing [s / pick] | proposals [s / pick] | selection [s / pick] | planning [s / pick] | compute [s / pick] | "
            "hidden [s / pick] | execution [sim s / pick] | real-time factor | compute share | MPPH (sim) | MPPH (sim + compute) | "
            "MPPH (pipelined) | picks | runs |",
            "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for key, g in groups:
        st = g["stages"]
        rtf = g["real_time_factor"]
        out.append(f"| {name(key, g)} | {_v(st['sensing']['s_per_pick'], 2)} | {_v(st['proposals']['s_per_pick'], 2)} | "
                   f"{_v(st['selection']['s_per_pick'], 2)} | {_v(st['planning']['s_per_pick'], 2)} | {_v(g['compute_s_per_pick'], 2)} | "
                   f"{_v(g['compute_hidden_s'] / g['successes'] if g['successes'] else None, 2)} | "
                   f"{_v(g['execution_sim_s_per_pick'], 2)} | {_v(rtf, 2, 'x')} | "
                   f"{_v(None if g['compute_share'] is None else 100 * g['compute_share'], 0, ' %')} | {g['mpph_sim']:.0f} | "
                   f"{g['mpph_with_compute']:.0f} | {g['mpph_pipelined']:.0f} | {g['successes']} | {g['runs']} |")
    out += ["", "Hidden: compute that ran while the arms went on with the motions, tool commands and waits they had been "
            "given before it (the simulator stands still while a job runs; a real robot would not wait for it). "
            "MPPH (pipelined) counts the rest of the compute, MPPH (sim + compute) all of it."]
    rtf_runs = report["all"]["real_time_factor_runs"]
    if rtf_runs:
        stat = Stat(**rtf_runs)
        out += ["", f"Real-time factor per run: {fmt(stat, digits=2)} (min {stat.min:.2f}, max {stat.max:.2f}). "
                f"Setup before each mission (world build, settling, planners) took {report['all']['setup_wall_s']:.0f} s "
                f"of wall time in all, outside the figures above."]
    return "\n".join(out) + "\n"


def write_profile(records: list[dict], out_dir: str | Path) -> tuple[Path, Path, str]:
    """Write ``profile.json`` and ``profile.md``; returns their paths and the markdown text."""
    report = speed_report(records)
    text = render_profile(report)
    jpath, mpath = Path(out_dir) / PROFILE_JSON, Path(out_dir) / PROFILE_MD
    jpath.write_text(json.dumps(report, indent=2) + "\n")
    mpath.write_text(text)
    return jpath, mpath, text
