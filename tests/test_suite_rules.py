"""The suite's own rule: a test that runs a pipeline command in a process of its own is marked slow."""
import subprocess
import sys

import pytest

from conftest import _pipeline_command


@pytest.mark.parametrize("args, module", [
    ([sys.executable, "-m", "sbotlab", "evolve", "--seed=1"], "sbotlab"),
    ([sys.executable, "-m", "sbotlab.cli.book", "execute", "a.md"], "sbotlab.cli.book"),
    (["python", "-m", "snakemake", "-n"], "snakemake"),
    ("python -m sbotlab digest a.nc", "sbotlab"),
    ([sys.executable, "-c", "print(1)"], None),
    (["chromium", "--headless", "-m", "x"], None),
    (["sleep", "30"], None),
])
def test_pipeline_commands_are_recognised(args, module):
    assert _pipeline_command(args) == module


def test_a_test_without_the_slow_marker_cannot_start_one():
    with pytest.raises(AssertionError, match="not marked slow"):
        subprocess.run([sys.executable, "-m", "sbotlab", "--help"], capture_output=True)
    assert subprocess.run([sys.executable, "-c", "pass"]).returncode == 0  # other processes start as usual


@pytest.mark.slow
def test_a_slow_test_can():
    # The guard lets a slow test through to the real command line: its help lists the pipeline's commands.
    proc = subprocess.run([sys.executable, "-m", "sbotlab", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "evolve" in proc.stdout and "posteval" in proc.stdout


def test_the_in_process_tests_of_a_file_are_one_group(request):
    # conftest.pytest_collection_modifyitems: --dist loadgroup then runs them on one worker
    group = request.node.get_closest_marker("xdist_group")
    assert group is not None and group.args == ("test_suite_rules.py",)


@pytest.mark.slow
def test_a_slow_test_is_in_no_group(request):
    assert request.node.get_closest_marker("xdist_group") is None


# These two run in this order, on one worker (the file is one group).
def test_a_command_run_in_a_test_records_its_command_line(capsys):
    from sbotlab import cli
    from sbotlab.data import io

    assert cli.main(["figure", "list"]) == 0
    assert io.provenance()["command"] == "sbotlab figure list"


def test_the_next_test_starts_without_it():
    from sbotlab.data import io

    assert "command" not in io.provenance()
