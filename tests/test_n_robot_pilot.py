"""bench/n_robot_pilot.py: it tests each run's last best controller as the scalability stage does."""
import importlib.util
import json
from pathlib import Path

import numpy as np

from sbotlab.engine import swarm
from sbotlab.evolution import evolve
from sbotlab.stages.scalability import graph_measures
from settings import run_config

_PATH = Path(__file__).resolve().parents[1] / "bench" / "n_robot_pilot.py"
SMALL = dict(population=10, n_parents=2, copies=5, theta_n=2, trials_per_duplet=1, generations=2)


def _pilot():
    spec = importlib.util.spec_from_file_location("n_robot_pilot", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_pilot_reads_each_run_s_robot_count_and_tests_its_last_best(tmp_path, capsys):
    three, two = tmp_path / "three.nc", tmp_path / "two.nc"
    evolve.evolve(evolve.RunConfig(4, run_config(4, **SMALL).evolution, n_robots=3), three, log=lambda s: None)
    evolve.evolve(run_config(4, **SMALL), two, log=lambda s: None)
    assert _pilot().main(["--evolved", str(three), "--cloned", str(two), "--robots", "2", "3", "--trials", "8"]) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [(r["run"], r["evolved_for"], r["n_robots"]) for r in rows] == [
        ("three.nc", 3, 2), ("three.nc", 3, 3), ("two.nc", 2, 2), ("two.nc", 2, 3)]
    # each row is the scalability protocol's on that run's last best genotype
    from sbotlab.data import io

    best = io.open_dataset(three).best_genotype.values[-1:]
    result = swarm.run(best, swarm.ring_starts(_pilot().SEED, 3, 8), _pilot().TIME_CAP)
    assert rows[1]["one_structure"] == int(graph_measures(result.grip_step >= 0)["one_structure"].sum())
    assert rows[1]["collisions"] == float(result.n_collisions.mean())
    assert sum(k for _, k in rows[1]["shapes"]) <= 8 and rows[1]["shapes"][0][1] >= 3  # three shapes at most
    for r in rows:
        lo, hi = r["one_ci"]
        assert 0 <= lo <= r["one_structure"] / r["trials"] <= hi <= 1
        assert r["one_structure"] <= r["any_grip"] <= r["trials"] and 1 <= r["largest"] <= r["n_robots"]
    assert not np.isnan(rows[0]["collisions"])
    # an earlier generation's best, for runs of different lengths
    assert _pilot().main(["--cloned", str(two), "--robots", "2", "--trials", "8", "--generation", "0"]) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])[0]
    assert first["generation"] == 0 and first["best_F"] == float(io.open_dataset(two).best_fitness.values[0])
