"""The wall-time estimator: its work model, and its projection at the test scale against Snakemake's benchmark files."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from sbotlab.settings import config as cfg
from sbotlab.tools import estimate

REPO = Path(__file__).resolve().parents[1]


def _config(scale):
    return cfg.resolve({"scale": scale}, scales_dir=REPO / "config" / "scales")


def test_work_model_counts_the_trials_each_job_runs():
    paper = _config("paper")
    assert estimate.job_trials("evolve", paper, 4, 1.0) == 10_000 * 100 * 40
    assert estimate.pool_size(paper, 4) == 20_000  # the paper's pool
    assert estimate.job_trials("select_chunk", paper, 4, 1.0) == 20_000 / 20 * 36_000
    # Racing's fraction applies to raced selection only.
    assert estimate.job_trials("select_chunk", paper, 4, 0.25) == 20_000 / 20 * 36_000 * 0.25
    exhaustive = cfg.merge(paper, {"selection": {"method": "exhaustive"}})
    assert estimate.job_trials("select_chunk", exhaustive, 4, 0.25) == 20_000 / 20 * 36_000
    assert estimate.job_trials("posteval", paper, 4, 1.0) == 36_000
    # The race sample: one paper-sized chunk (1,000 members) at the paper's settings, or this scale's whole pool;
    # at the quick scale the paper's settings too, at the test scale its own.
    assert paper["race_sample"]["of"] == "paper" == _config("quick")["race_sample"]["of"]
    assert estimate.job_trials("race_sample", paper, 4, 0.1) == pytest.approx(1000 * 36_000 * 0.1)
    assert estimate.job_trials("race_sample", _config("quick"), 4, 0.1) == pytest.approx(1000 * 36_000 * 0.1)
    test = _config("test")
    ev, sel = test["evolution"], test["selection"]
    assert test["race_sample"]["of"] == "test"
    chunk = -(-estimate.pool_size(test, estimate.default_pooled_runs(test)) // sel["chunks"])
    here = (ev["generations"] - sel["first_generation"]) // sel["stride"]
    trials = sel["theta_n"] * (sel["theta_n"] + 1) // 2 * sel["trials_per_duplet"]
    assert estimate.job_trials("race_sample", test, 1, 0.5) == pytest.approx(min(here, chunk) * trials * 0.5)
    assert estimate.job_trials("figures_posteval", paper, 4, 1.0) == 0
    # an N-robot trial costs 1.1 N two-robot trials: N = 2, 3, 4, 6
    assert estimate.job_trials("scalability", paper, 4, 1.0) == pytest.approx(1000 * 1.1 * (2 + 3 + 4 + 6))
    # The N-robot study: none by default; a three-robot run is 40 trials of up to 500 steps per genotype, at
    # 3.3 two-robot trials' cost each; its selection, every run's pool and last best on 25 trial sets.
    assert estimate.job_trials("swarm_evolve", _config("quick"), 4, 1.0) == 0
    study = cfg.merge(_config("quick"), {"swarm_evolution": {"n_robots": [3]}})
    assert estimate.job_trials("swarm_evolve", study, 4, 1.0) == pytest.approx(2000 * 100 * 40 * 3.3 * 2)
    assert estimate.job_trials("swarm_select", study, 4, 1.0) == pytest.approx(4 * (100 + 1) * 25 * 40 * 3.3 * 2)
    assert estimate.base_rule("swarm_scalability") == "scalability"
    assert estimate.job_kind("swarm_figures") == estimate.job_kind("figures_phases") == "figure_job"


def test_projection_adds_jobs_and_spreads_them_over_the_cores():
    unit = {"s_per_trial_step": 1e-7, "mean_trial_steps": 200.0, "engine_job_s": 5.0, "data_job_s": 3.0,
            "figure_job_s": 4.0, "notebook_s": 5.0}
    jobs = {"all": 1, "evolve": 4, "evolution_combined": 1, "figures_posteval": 1, "book_notebook": 3,
            "variant_evolve": 2}
    quick = _config("quick")
    p = estimate.project(quick, jobs, unit, 2, 1, 1.0)
    evolve = 5.0 + quick["evolution"]["generations"] * 100 * 40 * 200 * 1e-7
    assert p["rules"]["evolve"]["seconds_per_job"] == pytest.approx(evolve)
    assert p["rules"]["evolve"]["wall_s"] == pytest.approx(2 * evolve)
    # A variant's rule costs what the rule it reuses costs.
    assert p["rules"]["variant_evolve"]["seconds_per_job"] == pytest.approx(evolve)
    assert p["rules"]["evolution_combined"]["kind"] == "data_job"
    assert p["rules"]["figures_posteval"]["seconds_per_job"] == 4.0
    assert p["rules"]["book_notebook"]["wall_s"] == pytest.approx(7.5)
    assert p["wall_s"] == pytest.approx(2 * evolve + 3.0 + 4.0 + 7.5 + evolve)
    assert p["job_seconds"] == pytest.approx(6 * evolve + 3.0 + 4.0 + 15.0)


def _units(**changed) -> dict:
    """A complete set of unit costs, as ``sbotlab estimate --measure-only --json`` writes it."""
    unit = {"s_per_trial_step": 2e-7, "cpu_s_per_trial_step": 1e-7, "ns_per_executed_trial_step": 150.0,
            "compile_s": 1.5, "mean_trial_steps": 200.0,
            **{f"{k}_s": 2.0 for k in estimate.UNIT_COST_KINDS}, **{f"{k}_cpu_s": 1.0 for k in estimate.UNIT_COST_KINDS}}
    return {**unit, **changed}


def test_the_unit_costs_job_is_costed_at_what_measuring_them_took():
    unit = _units(unit_costs_s=30.0, unit_costs_cpu_s=25.0)
    jobs = {"book_unit_costs": 1, "book_engine_speed": 1}
    p = estimate.project(_config("quick"), jobs, unit, 2, 1, 1.0)["rules"]
    assert p["book_unit_costs"]["kind"] == "unit_costs" and p["book_unit_costs"]["seconds_per_job"] == 30.0
    assert p["book_engine_speed"]["kind"] == "engine_job"
    at_cpu = estimate.project(_config("quick"), jobs, estimate.cpu_unit(unit), 2, 1, 1.0)["rules"]
    assert at_cpu["book_unit_costs"]["seconds_per_job"] == 25.0


def test_the_figure_job_sample_is_the_workflow_s_job_for_the_evolution():
    """The figure job's unit cost is measured on a job the workflow runs: figures_evolution's figures, in one
    command, as the rule runs it."""
    from sbotlab.plots import figures

    args = dict(estimate.JOB_SAMPLES)["figure_job"]
    assert args[0] == "figure" and args[1].split(",") == figures.groups()["evolution"] and "--out-dir" in args
    assert estimate.job_kind(figures.rule_name(args[1].split(",")[0])) == "figure_job"


def test_a_failing_dry_run_says_why_wherever_snakemake_wrote_it(monkeypatch):
    """Snakemake writes a missing input to stdout, a bad config to stderr: the error carries both."""
    import subprocess

    def fails(cmd, **kwargs):
        return subprocess.CompletedProcess(cmd, 1, stdout="MissingInputException in rule figures_evolution",
                                           stderr="Using workflow specific profile profiles/default")
    monkeypatch.setattr(estimate.subprocess, "run", fails)
    with pytest.raises(RuntimeError, match=r"(?s)dry run failed.*profile.*MissingInputException in rule figures_e"):
        estimate._dry_run(".", "--config", "scale=test")


@pytest.mark.slow  # runs the sample commands in processes of their own
def test_a_failing_job_sample_says_which_and_why(monkeypatch):
    monkeypatch.setattr(estimate, "JOB_SAMPLES", (("figure_job", ["figure", "nope", "x.nc", "--out", "x.png"]),))
    with pytest.raises(RuntimeError, match=r"(?s)figure_job sample `sbotlab figure nope.*exit 2.*unknown figure 'nope'"):
        estimate.measure_jobs(repeats=1)


def test_unit_costs_round_trip_and_a_damaged_file_is_refused_naming_what_is_wrong(tmp_path):
    import json

    good = tmp_path / "unit_costs.json"
    good.write_text(json.dumps(_units()))
    assert estimate.load_units(good) == _units()
    for name, text, words in [("text.json", "not json", ["text.json", "not a file of unit costs"]),
                              ("list.json", "[1, 2]", ["list.json", "compile_s"]),
                              ("short.json", json.dumps({k: v for k, v in _units().items() if k != "notebook_cpu_s"}),
                               ["short.json", "notebook_cpu_s"]),
                              ("word.json", json.dumps(_units(unit_costs_s="fast")), ["word.json", "unit_costs_s"])]:
        (tmp_path / name).write_text(text)
        with pytest.raises(ValueError) as exc:
            estimate.load_units(tmp_path / name)
        assert all(w in str(exc.value) for w in words), str(exc.value)
        assert "--measure-only" in str(exc.value)
    with pytest.raises(ValueError, match="missing.json"):
        estimate.load_units(tmp_path / "missing.json")


@pytest.mark.parametrize("args, message", [
    (["--measure-only", "--unit-costs", "u.json"], "give one of them"),
    (["--unit-costs", "nowhere.json"], "--unit-costs: nowhere.json"),
    (["--measure-only", "--job-repeats", "0"], "--job-repeats must be >= 1, got 0"),
])
def test_the_estimate_command_refuses_unit_costs_it_cannot_use(tmp_path, capsys, monkeypatch, args, message):
    from sbotlab import cli

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(["estimate", *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_batched_runs_are_one_job_of_all_runs_trials():
    paper = _config("paper")
    assert estimate.job_trials("evolve_runs", paper, 4, 1.0) == 20 * estimate.job_trials("evolve", paper, 4, 1.0)


def _benchmark_seconds(root: Path, column: str = "s") -> float:
    """The sum over the test scale's benchmark files of one column: wall seconds (s) or CPU seconds (cpu_time)."""
    total = 0.0
    for path in (root / "benchmarks" / "test").rglob("*.tsv"):
        with open(path) as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        total += float(rows[-1][column])
    return total


@pytest.fixture(scope="module")
def test_scale_estimate(e2e_root):
    """The test scale projected from the unit costs that the build's own ``book_unit_costs`` job measured."""
    return estimate.estimate("test", cores=2, root=e2e_root,
                             unit=estimate.load_units(e2e_root / "data" / "test" / "unit_costs.json"))


@pytest.mark.slow
def test_the_test_scale_projection_costs_every_job_the_build_ran_at_the_measured_cpu_time_s_order(
        e2e_root, test_scale_estimate):
    """Every job the build ran is costed (exactly), and the projected CPU time is of the measured one's order.

    At the test scale every job is all fixed cost: an interpreter, its imports and compiling its kernels, which
    the compilation cache's state moves (the samples compile theirs, as a fresh build's jobs do; the shared
    build's jobs share the suite's cache), and the samples run while the suite loads both cores. In fresh-clone
    suites the projection has come out between 38 % below and 50 % above the build's benchmark files (8 % below
    for a build alone; docs/measurements/2026-12-test-suite-times.md), so the bound is a half to twice: it
    catches a rule costed twice or not at all, or a unit gone wrong.
    """
    benchmarks = list((e2e_root / "benchmarks" / "test").rglob("*.tsv"))
    measured = _benchmark_seconds(e2e_root, "cpu_time")
    assert measured > 0 and benchmarks
    r = test_scale_estimate
    assert r["rules"]["evolve"]["jobs"] == 2 and "book" in r["rules"] and "workflow_config" not in r["rules"]
    assert sum(row["jobs"] for row in r["rules"].values()) == len(benchmarks), "a job costed twice or not at all"
    assert 0.5 * measured <= r["job_cpu_seconds"] <= 2 * measured, (r["job_cpu_seconds"], measured)


def test_chunk_runtime_estimate_grows_with_the_pool():
    cfg = {"evolution": {"runs": 20, "generations": 10_000},
           "selection": {"first_generation": 5000, "stride": 1, "theta_n": 8, "trials_per_duplet": 1000, "chunks": 20}}
    big = estimate.chunk_runtime_minutes(cfg)
    cfg["selection"]["stride"] = 100
    assert big > estimate.chunk_runtime_minutes(cfg) >= 10
    # 20 runs x 50 pooled generations over 20 chunks: 50 members x 36 000 trials x 3e-4 s, doubled, plus 5 min
    assert estimate.chunk_runtime_minutes(cfg) == 18 + 5


def test_the_recorded_traces_are_the_phase_stage_s_engine_work():
    quick = _config("quick")
    assert estimate.job_trials("traces", quick, 1, 1.0) == estimate.RECORDED_TRIAL_COST * quick["phases"]["trials"]
    assert estimate.job_trials("phases", quick, 1, 1.0) == 0  # it analyses the traces


def test_runtime_grows_with_the_work_and_has_a_floor():
    paper = _config("paper")
    assert estimate.job_runtime_minutes("posteval", paper) == estimate.RUNTIME_FLOOR_MINUTES
    # 10,000 generations x 4,000 trials x 3e-4 s, doubled, plus 5 min; all 20 runs in one job: 20 times the work
    assert estimate.job_runtime_minutes("evolve", paper) == 400 + 5
    assert estimate.job_runtime_minutes("variant_evolve_runs_x", paper) == 20 * 400 + 5
    # A robot-test trial runs to the time cap: twice the cap, twice the work
    big = cfg.merge(paper, {"robot_tests": {"trials_per_duplet": 1000}})
    longer = cfg.merge(big, {"robot_tests": {"time_cap": 2 * big["robot_tests"]["time_cap"]}})
    once, twice = (estimate.job_runtime_minutes("robot_tests", c) - estimate.RUNTIME_START_MINUTES for c in (big, longer))
    assert once > estimate.RUNTIME_FLOOR_MINUTES and twice in (2 * once - 1, 2 * once)  # rounded up


@pytest.mark.slow
def test_every_engine_rule_asks_snakemake_for_the_estimator_s_runtime(tmp_path):
    """One work formula: the runtime each engine rule gives a cluster is job_runtime_minutes of the trials
    the estimator counts, at the paper scale (where no rule sits at the floor by accident of size)."""
    from conftest import copy_worktree

    import re

    root = copy_worktree(tmp_path / "repo")
    paper = _config("paper")
    seen = {}
    for block in re.split(r"\n(?=rule \w+:\n)", estimate._dry_run(root, "--config", "scale=paper")):
        head, runtime = re.match(r"rule (\w+):\n", block), re.search(r"runtime=(\d+)", block)
        if head and runtime:
            seen[head.group(1)] = int(runtime.group(1))
    engine = {rule: minutes for rule, minutes in seen.items()
              if estimate.base_rule(rule) in estimate.ENGINE_RULES and rule not in ("race_sample", "book_engine_speed")}
    assert {"evolve", "select_chunk", "posteval", "traces", "robot_tests", "scalability", "run_findings"} <= set(engine)
    want = {rule: estimate.job_runtime_minutes(rule, paper) for rule in engine}
    assert engine == want
    assert seen["evolve"] > estimate.RUNTIME_FLOOR_MINUTES and seen["select_chunk"] > estimate.RUNTIME_FLOOR_MINUTES
    # and the N-robot study's rules, with each robot count's own config
    study = cfg.merge(paper, {"swarm_evolution": {"n_robots": [3]}})
    swarm = {}
    for block in re.split(r"\n(?=rule \w+:\n)", estimate._dry_run(root, "--config", "scale=paper",
                                                                 "swarm_evolution={n_robots: [3]}")):
        head, runtime = re.match(r"rule (\w+):\n", block), re.search(r"runtime=(\d+)", block)
        if head and runtime and head.group(1).startswith("swarm_"):
            swarm[head.group(1)] = int(runtime.group(1))
    assert {"swarm_evolve", "swarm_select", "swarm_scalability"} <= set(swarm)
    assert {rule: swarm[rule] for rule in ("swarm_evolve", "swarm_select", "swarm_scalability")} == {
        rule: estimate.job_runtime_minutes(rule, study) for rule in ("swarm_evolve", "swarm_select", "swarm_scalability")}


def _evolution_with_steps(per_trial, population=10, theta_n=2, trials_per_duplet=2):
    """An evolution dataset whose runs recorded ``per_trial`` (runs x generations) mean steps per trial."""
    import json

    import numpy as np

    from sbotlab.data import contracts

    per_trial = np.asarray(per_trial, float)
    trials = population * theta_n * (theta_n + 1) // 2 * trials_per_duplet
    R, G = per_trial.shape
    config = {"evolution": {"population": population, "theta_n": theta_n, "trials_per_duplet": trials_per_duplet}}
    return contracts.EVOLUTION.build(sizes={"run": R, "generation": G, "gene": 263},
                                     attrs={"config": json.dumps(config)},
                                     trial_steps=np.where(per_trial < 0, -1, per_trial * trials).astype(np.int64))


def test_evolution_length_follows_the_recorded_profile_and_extrapolates_its_plateau():
    import numpy as np

    profile = np.linspace(200, 110, 10)
    evo = _evolution_with_steps([profile, profile + 20])
    assert estimate.evolution_length(evo, 10) == pytest.approx(profile.mean() + 10)
    assert estimate.evolution_length(evo, 4) == pytest.approx(profile[:4].mean() + 10)
    # Beyond the measured generations: the last tenth's mean (here the last generation, 110 + 10).
    assert estimate.evolution_length(evo, 30) == pytest.approx(((profile + 10).sum() + 20 * 120) / 30)
    # A run that did not record every generation is left out; none recorded: an error.
    gap = profile.copy()
    gap[3] = -1
    assert estimate.evolution_length(_evolution_with_steps([profile, gap]), 10) == pytest.approx(profile.mean())
    with pytest.raises(ValueError, match="records its trial-steps"):
        estimate.evolution_length(_evolution_with_steps([gap]), 10)


def test_measured_lengths_replace_the_random_genotypes_length_where_a_build_measured_them(tmp_path):
    import numpy as np

    from sbotlab.data import contracts, io

    quick = _config("quick")
    evo = _evolution_with_steps([np.full(5, 150.0)])
    io.write_dataset(evo, tmp_path / "evolution.nc", config=io.dataset_config(evo), contract=contracts.EVOLUTION)
    io.write_dataset(contracts.POSTEVAL.build(sizes={"duplet": 2, "trial": 3}, other_sizes=1,
                                              end_step=np.full((2, 3), 90, np.int32)),
                     tmp_path / "posteval.nc", config={}, contract=contracts.POSTEVAL)
    measured = estimate.measured_lengths(tmp_path, quick)
    assert measured == {"evolution": pytest.approx(150.0), "controller": pytest.approx(90.0)}
    unit = {"s_per_trial_step": 1e-7, "mean_trial_steps": 200.0, "engine_job_s": 5.0, "data_job_s": 3.0,
            "figure_job_s": 4.0, "notebook_s": 5.0, "measured_lengths": measured}
    jobs = {"evolve": 1, "select_chunk": 1, "posteval": 1, "traces": 1, "robot_tests": 1}
    rules = estimate.project(quick, jobs, unit, 2, 1, 1.0)["rules"]
    work = {rule: rules[rule]["seconds_per_job"] - 5.0 for rule in jobs}
    assert work["evolve"] == pytest.approx(estimate.job_trials("evolve", quick, 1, 1.0) * 150 * 1e-7)
    assert work["select_chunk"] == pytest.approx(estimate.job_trials("select_chunk", quick, 1, 1.0) * 90 * 1e-7)
    assert work["posteval"] == pytest.approx(estimate.job_trials("posteval", quick, 1, 1.0) * 90 * 1e-7)
    # Not measured (traces): the engine sample's length; robot tests: the time cap.
    assert work["traces"] == pytest.approx(estimate.job_trials("traces", quick, 1, 1.0) * 200 * 1e-7)
    assert estimate.trial_length("robot_tests", quick, unit) == quick["robot_tests"]["time_cap"]
    assert estimate.trial_length("variant_evolve", quick, unit) == pytest.approx(150.0)


def test_race_sample_races_one_chunk_of_the_target_scale_s_size_at_its_settings():
    from test_selection import make_evolution

    from sbotlab.stages import selection

    evo = make_evolution(runs=(1, 2, 3), generations=6)  # fallback pool: run 2, generations 0-5
    target = cfg.merge(_config("test"), {
        "evolution": {"runs": 2, "generations": 6},
        "selection": {"first_generation": 0, "stride": 1, "theta_n": 2, "trials_per_duplet": 4, "chunks": 4,
                      "seed": 17, "race_first": 1, "race_z": 0.0, "method": "exhaustive"}})
    # The target's pool: 2 runs x 6 generations over 4 chunks = 3 members per chunk.
    ds = selection.race_sample(evo, 0, target, pooled_runs=2)
    assert ds.attrs["sample_members_per_chunk"] == 3 and ds.attrs["chunks"] == 2
    assert ds.sizes["member"] == 3 and ds["member"].values.tolist() == [0, 1, 2]
    assert ds.attrs["method"] == "racing" and ds.attrs["n_trials"] == 3 * 4 and ds.attrs["seed"] == 17
    assert ds.attrs["race_round_trials"].tolist() == [3, 6, 12] and ds.attrs["sample_of"] == "test"
    # z = 0: every member below the first slice's best mean is dropped, so racing saved work.
    assert 0 < (ds["dropped_round"] == -1).sum() < 3
    assert estimate.racing_fraction_from_dataset(ds) < 1.0


def test_the_estimate_against_a_build_is_per_rule_and_calls_a_rule_off_beyond_30_percent(tmp_path):
    bench = tmp_path / "benchmarks" / "test"
    for job, cpu in (("evolve/run1", 10.0), ("evolve/run2", 12.0), ("posteval/posteval", 100.0)):
        (bench / job).parent.mkdir(parents=True, exist_ok=True)
        (bench / f"{job}.tsv").write_text(f"s\th:m:s\tmax_rss\tcpu_time\n{cpu}\t0:00:01\t100\t{cpu}\n")
    rules = {"benchmarks/test/evolve/run1.tsv": "evolve", "benchmarks/test/evolve/run2.tsv": "evolve",
             "benchmarks/test/posteval/posteval.tsv": "posteval"}
    unit = {"cpu_s_per_trial_step": 1e-7, "s_per_trial_step": 1e-7, "mean_trial_steps": 100.0,
            **{f"{k}_cpu_s": 1.0 for k in estimate.UNIT_COST_KINDS}, **{f"{k}_s": 1.0 for k in estimate.UNIT_COST_KINDS}}
    test = _config("test")
    df = estimate.versus_build(bench, test, unit, root=tmp_path, rules=rules).set_index("rule")
    ev = test["evolution"]
    evolve = 1.0 + ev["generations"] * ev["population"] * 40 * 100 * 1e-7  # per job, at the CPU rates
    assert df.loc["evolve", "jobs"] == 2
    assert df.loc["evolve", "projected_cpu_s"] == pytest.approx(2 * evolve)
    assert df.loc["evolve", "measured_cpu_s"] == pytest.approx(22.0)
    assert df.loc["posteval", "ratio"] == pytest.approx(100.0 / df.loc["posteval", "projected_cpu_s"])
    assert bool(df.loc["posteval", "off"]) == (abs(df.loc["posteval", "ratio"] - 1) > estimate.PROJECTION_TOLERANCE)
    assert bool(df.loc["posteval", "off"])  # 100 s measured against about 1.4 s projected
