"""``pgs bench``: seeded runs, results.jsonl, the table recomputed from it, workers, resume, bad flags.

The sweeps here are tiny (2 objects, 2 attempts, kinematic backend). The budgets that decide a
mission are counts (IK starts, OMPL iterations, shortcut rounds, line IK descents), so the outcome is
a function of the seeds alone, as the 1-worker / 2-worker comparison checks; the sweeps pass a config
file (``BUDGETS``: a larger IK time ceiling) so that the workers' use of ``--config`` is covered too.
"""

from __future__ import annotations

import json
import shutil

import pytest

from executive.bench.results import deterministic_view, load_results
from executive.bench.stats import Stat
from executive.bench.sweep import BenchError, BenchSpec, run_seed
from executive.bench.table import aggregate, render_table
from executive.cli import main
from executive.events import read_events
from executive.metrics import summarize

BUDGETS = "planning:\n  ik: {time_budget_ms: 100.0}\n"
SEED = 5


def bench_args(out, config, *extra) -> list[str]:
    return ["bench", "--methods", "pgs,suction-only", "--objects", "2", "--repeats", "1", "--backend", "kinematic",
            "--max-attempts", "2", "--seed", str(SEED), "--config", str(config), "--out", str(out), *extra]


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench_cfg") / "budgets.yaml"
    path.write_text(BUDGETS)
    return path


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory, config_file):
    out = tmp_path_factory.mktemp("bench_serial")
    assert main(bench_args(out, config_file, "--profile")) == 0
    return out


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory, config_file):
    out = tmp_path_factory.mktemp("bench_pool")
    assert main(bench_args(out, config_file, "--workers", "2")) == 0
    return out


def test_sweep_records_one_line_per_run_on_the_same_scene(serial_sweep):
    records = load_results(serial_sweep / "results.jsonl")
    assert [r["key"] for r in records] == ["n02-r1-pgs-analytic", "n02-r1-suction-only-analytic"]
    seed = run_seed(SEED, 2, 1)
    for r in records:
        assert r["seed"] == r["scene_seed"] == seed and r["base_seed"] == SEED and r["objects"] == 2 and r["repeat"] == 1
        assert r["backend"] == "kinematic" and r["budget"] == 2 and r["attempts"] <= 2
        assert r["success_rate"] == (round(r["successes"] / r["attempts"], 3) if r["attempts"] else 0.0)
        assert r["completion_rate"] == round(r["removed"] / r["objects"], 3)
        # the summary the run wrote agrees with its event log and with the record
        events = read_events(serial_sweep / "runs" / r["key"] / "mission.jsonl")
        again = summarize(events)
        assert {k: r[k] for k in again} == again
        assert r["event_counts"]["perceive"] == sum(e["event"] == "perceive" and not e.get("reused") and not e.get("carried_over")
                                                    for e in events)
        assert r["event_counts"].get("perceive_reused", 0) == sum(e["event"] == "perceive" and bool(e.get("reused")) for e in events)
    pgs, suction = records
    assert pgs["actions"] == {"grasp": True, "suction": True, "push": True}
    assert suction["actions"] == {"grasp": False, "suction": True, "push": False}
    # both methods cleared the same scene, settled the same way
    assert pgs["scene_digest"] == suction["scene_digest"] and pgs["settled_digest"] == suction["settled_digest"]
    assert sum(pgs["scene_families"].values()) == 2
    manifest = json.loads((serial_sweep / "bench.json").read_text())
    assert manifest["settings"]["base_seed"] == SEED and manifest["sessions"][-1]["runs_finished"] == 2


def test_table_is_recomputed_from_results_alone(serial_sweep, capsys):
    table = (serial_sweep / "table.md").read_text()
    assert table == render_table(load_results(serial_sweep / "results.jsonl"))
    assert "| PGS (tri-mode) | Yes | Yes | Yes |" in table and "| suction only | No | Yes | No |" in table
    assert (serial_sweep / "plots" / "rates.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    profile = json.loads((serial_sweep / "profile.json").read_text())
    assert profile["all"]["runs"] == 2 and set(profile["all"]["stages"]) >= {"sensing", "proposals", "selection", "planning"}
    (serial_sweep / "table.md").unlink()
    shutil.rmtree(serial_sweep / "plots")
    code, out, _ = run_cli(capsys, "bench", "--table-only", "--profile", "--out", str(serial_sweep))
    assert code == 0
    assert (serial_sweep / "table.md").read_text() == table
    assert (serial_sweep / "plots" / "rates.png").is_file()
    assert "# Speed report" in out and "real-time factor" in out


def test_one_and_two_workers_give_the_same_results(serial_sweep, pool_sweep):
    serial = load_results(serial_sweep / "results.jsonl")
    pooled = load_results(pool_sweep / "results.jsonl")
    assert [deterministic_view(r) for r in serial] == [deterministic_view(r) for r in pooled]
    manifest = json.loads((pool_sweep / "bench.json").read_text())
    assert manifest["sessions"][-1]["executor"] == "pool" and manifest["sessions"][-1]["workers"] == 2


def test_resume_skips_finished_runs(serial_sweep, config_file, tmp_path, capsys):
    out = tmp_path / "resumed"
    shutil.copytree(serial_sweep, out)
    before = (out / "results.jsonl").read_text()
    code, text, _ = run_cli(capsys, *bench_args(out, config_file))
    assert code == 0 and "2 already in" in text and "0 to run" in text
    assert (out / "results.jsonl").read_text() == before
    # an interrupted sweep: one run recorded, the next one's line cut short while being written
    first, second = before.splitlines()
    (out / "results.jsonl").write_text(first + "\n" + second[: len(second) // 2])
    code, text, _ = run_cli(capsys, *bench_args(out, config_file))
    assert code == 0 and "1 already in" in text and "1 to run" in text
    assert "n02-r1-suction-only-analytic" in text and "[1/1] n02-r1-pgs-analytic" not in text
    assert [deterministic_view(r) for r in load_results(out / "results.jsonl")] == \
        [deterministic_view(r) for r in load_results(serial_sweep / "results.jsonl")]
    assert len(json.loads((out / "bench.json").read_text())["sessions"]) == 3


def test_resume_refuses_a_sweep_with_other_settings(serial_sweep, config_file, tmp_path, capsys):
    out = tmp_path / "other"
    shutil.copytree(serial_sweep, out)
    args = bench_args(out, config_file)
    args[args.index("--seed") + 1] = str(SEED + 1)
    code, _, err = run_cli(capsys, *args)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("pgs: error: --out: ") and f"base_seed {SEED}" in err


@pytest.mark.parametrize("flags, message", [
    (["--methods", "pgs,dexnet"], "--methods: 'dexnet' is not valid (valid: pgs, grasp-suction, grasp-only, suction-only)"),
    (["--methods", "pgs,pgs"], "--methods: pgs given twice"),
    (["--objects", "14,0"], "--objects: 0 is outside [1, 60]"),
    (["--objects", "many"], "--objects: 'many' is not an integer (valid: 1..60)"),
    (["--repeats", "0"], "--repeats: 0 is outside [1, 1000]"),
    (["--scorer", "magic"], "--scorer: 'magic' is not valid (valid: analytic, learned)"),
    (["--backend", "ros"], "--backend: 'ros' is not valid (valid: mujoco, kinematic)"),
    (["--workers", "0"], "--workers: 0 is outside [1, 256]"),
    (["--workers", "2", "--ray", "auto"], "--workers and --ray: choose one"),
    (["--max-attempts", "-1"], "--max-attempts: -1 is outside [1, 1000]"),
    (["--table-only"], "--table-only: "),
])
def test_bad_flags_are_one_line_errors(capsys, tmp_path, flags, message):
    code, out, err = run_cli(capsys, "bench", *flags, "--out", str(tmp_path / "nothing"))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"pgs: error: {message}")
    assert not (tmp_path / "nothing" / "results.jsonl").exists()


def test_ray_missing_says_how_to_install_it(capsys, tmp_path):
    try:
        import ray  # noqa: F401
        pytest.skip("ray is installed")
    except ImportError:
        pass
    code, _, err = run_cli(capsys, "bench", "--ray", "auto", "--backend", "kinematic", "--out", str(tmp_path))
    assert code == 2 and err.count("\n") == 1 and "pip install 'pgs[ray]'" in err


def test_run_seeds_are_fixed_and_distinct():
    seeds = {(n, r): run_seed(0, n, r) for n in (14, 17, 20) for r in (1, 2, 3)}
    assert len(set(seeds.values())) == 9
    assert all(0 <= s < 2**31 for s in seeds.values())
    assert run_seed(0, 14, 1) == run_seed(0, 14, 1) != run_seed(1, 14, 1)


def test_spec_orders_runs_and_shares_scenes_across_methods():
    spec = BenchSpec(methods=("suction-only", "pgs"), objects=(20, 14), repeats=2, scorers=("analytic",), backend="kinematic",
                     seed=3, max_attempts=None, config_json="{}", config_digest="x")
    runs = spec.runs()
    assert [r.key for r in runs[:4]] == ["n14-r1-pgs-analytic", "n14-r1-suction-only-analytic", "n14-r2-pgs-analytic",
                                         "n14-r2-suction-only-analytic"]
    assert len(runs) == 8 and runs[0].seed == runs[1].seed != runs[2].seed
    with pytest.raises(BenchError, match=r"^--repeats: 0 is outside \[1, 1000\]$"):
        BenchSpec(("pgs",), (14,), 0, ("analytic",), "kinematic", 0, None, "{}", "x")


def _record(method: str, objects: int, repeat: int, successes: int, attempts: int, removed: int, sim_s: float) -> dict:
    actions = {"pgs": (True, True, True), "grasp-only": (True, False, False)}[method]
    return {"key": f"n{objects}-r{repeat}-{method}", "method": method, "scorer": "analytic", "objects": objects, "repeat": repeat,
            "base_seed": 0, "backend": "kinematic", "budget": objects + 5, "actions": dict(zip(("grasp", "suction", "push"), actions)),
            "successes": successes, "attempts": attempts, "removed": removed, "pushes": 1,
            "success_rate": successes / attempts, "completion_rate": removed / objects, "sim_time_s": sim_s,
            "mpph_sim": successes / (sim_s / 3600), "mpph_with_compute": successes / (2 * sim_s / 3600)}


def test_table_aggregates_means_and_spreads_per_method_and_object_count():
    records = [_record("pgs", 4, 1, 4, 4, 4, 40.0), _record("pgs", 4, 2, 3, 4, 3, 30.0),
               _record("grasp-only", 4, 1, 2, 4, 2, 20.0), _record("pgs", 6, 1, 5, 5, 6, 50.0)]
    rows = aggregate(records)
    four = {r.method: r for r in rows[4]}
    assert [r.method for r in rows[4]] == ["grasp-only", "pgs"]  # the paper's row order
    assert four["pgs"].sr.mean == pytest.approx(0.875) and four["pgs"].sr.std == pytest.approx(0.1767767, abs=1e-6)
    assert four["pgs"].cr.mean == pytest.approx(0.875) and four["pgs"].runs == 2
    assert four["pgs"].sim_s_per_pick.mean == pytest.approx(10.0) and four["pgs"].mpph_sim.mean == pytest.approx(360.0)
    overall = {r.method: r for r in rows[None]}
    assert overall["pgs"].runs == 3 and overall["pgs"].cr.mean == pytest.approx((1.0 + 0.75 + 1.0) / 3)
    text = render_table(records)
    assert "| PGS (tri-mode) | Yes | Yes | Yes | 87.5 ± 17.7 | 87.5 ± 17.7 | 360 ± 0 |" in text
    assert "## 4 objects (prehensile-attempt budget 9)" in text and "## 6 objects" in text
    assert Stat.of([None, 2.0]).n == 1 and Stat.of([]) is None


def test_ray_tasks_give_the_same_results(serial_sweep, config_file, tmp_path):
    pytest.importorskip("ray")  # optional: pip install 'pgs[ray]'
    out = tmp_path / "ray"
    assert main(bench_args(out, config_file, "--ray", "auto")) == 0
    assert [deterministic_view(r) for r in load_results(out / "results.jsonl")] == \
        [deterministic_view(r) for r in load_results(serial_sweep / "results.jsonl")]
    assert json.loads((out / "bench.json").read_text())["sessions"][-1]["executor"] == "ray"
