"""The command table: every entry resolves, every command builds its parser, and errors exit as documented."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from sbotlab import cli
from sbotlab.book import commands as book_commands
from sbotlab.cli import book
from sbotlab.settings import arguments


@pytest.mark.parametrize("table", [cli.COMMANDS, book.COMMANDS], ids=["sbotlab", "sbotlab.cli.book"])
def test_every_command_resolves_and_returns_a_handler(table):
    # A misspelt module or function in the table fails here, not by the command vanishing.
    for name, (target, help_) in table.items():
        assert help_, name
        parser = argparse.ArgumentParser(prog=name)
        handler = cli.resolve(target)(parser)
        assert callable(handler), f"{name}: {target} returned {handler!r}, not the command's handler"


def test_a_misspelt_entry_is_an_import_error():
    with pytest.raises(ModuleNotFoundError):
        cli.resolve("sbotlab.stages.nosuch:run")
    with pytest.raises(AttributeError):
        cli.resolve("sbotlab.cli.demo:nosuch_arguments")


def test_every_command_a_rule_calls_exists_and_every_command_is_documented():
    # The workflow's rules call commands by name: a renamed command must fail here, not in a build.
    root = Path(__file__).resolve().parents[1]
    called = {m for f in (root / "workflow").rglob("*.smk")
              for m in re.findall(r"\{params\.sbotlab\} ([a-z][a-z-]*)", f.read_text())}
    assert called and called <= set(cli.COMMANDS), sorted(called - set(cli.COMMANDS))
    docs = (root / "docs" / "cli.md").read_text()
    undocumented = [name for name in cli.COMMANDS if f"`{name}`" not in docs]
    assert not undocumented, f"commands missing from docs/cli.md: {undocumented}"


def test_only_the_chosen_command_is_configured():
    parser, subparsers = cli.build_parser(["digest", "a.nc"])
    assert subparsers["digest"].get_default("func") is book_commands._run_digest
    assert subparsers["evolve"].get_default("func") is None
    args = parser.parse_args(["digest", "a.nc"])
    assert args.datasets == ["a.nc"]


def test_every_command_parses_its_help(capsys):
    for name in cli.COMMANDS:
        with pytest.raises(SystemExit) as exc:
            cli.main([name, "--help"])
        assert exc.value.code == 0, name
        assert f"usage: sbotlab {name}" in capsys.readouterr().out


def test_a_usage_error_prints_the_commands_usage_and_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["estimate", "--cores", "0"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: sbotlab estimate" in err and "sbotlab estimate: error: --cores must be >= 1, got 0" in err


def test_a_bad_world_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--world", "[1]", "digest", "a.nc"])
    assert exc.value.code == 2
    assert "--world must be a JSON object" in capsys.readouterr().err


def test_a_dataset_error_is_one_line_and_exit_1(tmp_path, capsys):
    missing = tmp_path / "nope.nc"
    assert cli.main(["digest", str(missing)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"sbotlab digest: error: dataset not found: {missing}"


def test_writable_output_refuses_a_folder(tmp_path):
    with pytest.raises(cli.UsageError, match="output path is a folder"):
        arguments.writable_output(tmp_path)
    assert arguments.writable_output(tmp_path / "new" / "x.nc") == tmp_path / "new" / "x.nc"
    assert (tmp_path / "new").is_dir()


@pytest.mark.parametrize("value, ok", [(0, True), (2**32 - 1, True), (2**32, False), (-1, False), (True, False),
                                       (3.5, False), (3.0, True), ("3", False), (float("nan"), False)])
def test_the_one_seed_check(value, ok):
    from sbotlab.data.seeds import is_seed

    assert is_seed(value) is ok


def test_python_m_sbotlab_book_has_its_own_commands(tmp_path, capsys):
    missing = tmp_path / "nope.nc"
    assert book.main(["digest", str(missing)]) == 1
    assert capsys.readouterr().err.startswith("python -m sbotlab.cli.book digest: error: dataset not found")
    with pytest.raises(SystemExit) as exc:
        book.main(["--world", "{}", "digest", str(missing)])  # no --world here
    assert exc.value.code == 2
