"""The ``sbotlab`` command line: ``sbotlab <command> [options]``.

``COMMANDS`` names every command, the function that adds its arguments (as
``"module:function"``) and its one-line help.  The function takes the
command's parser, adds the options and returns the handler; a command's
module is imported only when that command runs or its help is shown.  To add a
command, add a row here; to add an option, add one ``add_argument`` line to
the command's function.  A stage's settings are no such lines: they are read
from the workflow config, and their override options generated from the
stage's dataclass (``sbotlab.stages.add_options``); a new setting is a new
field there.

A handler raises ``UsageError`` for a bad argument (the command's usage and the
message, exit status 2).  A missing, damaged or mismatched input dataset
(``sbotlab.io.DatasetError``) and an output that cannot be written are reported
here, in ``run_command``, as one line naming the file, with exit status 1.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import shlex
import sys
from pathlib import Path

from .io import DatasetError, set_process_provenance
from .seeds import is_seed


class UsageError(Exception):
    """A bad command-line argument: ``main`` prints the command's usage and this message, exit status 2."""


# name -> ("module:function", help), in the order of ``sbotlab --help``.
COMMANDS = {
    "demo": ("sbotlab.demo:demo_arguments", "run one trial with a random genotype and print its record"),
    "evolve": ("sbotlab.evolve:evolve_arguments", "run (or resume) one evolutionary run, or several as one program"),
    "evolution-combine": ("sbotlab.evolve:combine_arguments", "stack per-run datasets into one"),
    "select-chunk": ("sbotlab.analyses.selection:chunk_arguments",
                     "evaluate one chunk of the selection pool on the Theta_n trial set"),
    "select-merge": ("sbotlab.analyses.selection:merge_arguments",
                     "merge the selection chunks and choose the controller"),
    "race-sample": ("sbotlab.analyses.selection:race_sample_arguments",
                    "race one chunk of this pool at another scale's selection settings (for the estimate)"),
    "posteval": ("sbotlab.analyses.posteval:posteval_arguments",
                 "post-evaluate the chosen controller on Theta_8 (Fig. 4)"),
    "snapshots": ("sbotlab.analyses.posteval:snapshots_arguments",
                  "record trials of the chosen controller for Fig. 3"),
    "noise-sweep": ("sbotlab.analyses.noise:sweep_arguments", "the noise sweep of Fig. 5 on the selected controller"),
    "noise-breakdown": ("sbotlab.analyses.noise:breakdown_arguments",
                        "symmetric success with only motor, sensor or initial noise scaled"),
    "traces": ("sbotlab.analyses.phases:traces_arguments",
               "record full traces of the selected controller (asymmetric and symmetric starts)"),
    "phases": ("sbotlab.analyses.phases:phases_arguments",
               "behavioural phases, oscillation, activations and symmetry breaking"),
    "robot-tests": ("sbotlab.analyses.robot_tests:robot_tests_arguments",
                    "the real-robot test protocol (Table 1) on the selected controller"),
    "scalability": ("sbotlab.analyses.scalability:scalability_arguments",
                    "the selected controller cloned onto N robots: do they still assemble, into one structure?"),
    "pool-roles": ("sbotlab.analyses.variants:pool_roles_arguments",
                   "role ratios of the top selection-pool members, and which are tied"),
    "run-findings": ("sbotlab.analyses.findings:run_findings_arguments",
                     "every run's best genotype at several generations: success, roles, noise, RA phase"),
    "role-map": ("sbotlab.analyses.findings:role_map_arguments",
                 "who grips over a grid of start conditions with noise off, and how often noise changes it"),
    "variants-summary": ("sbotlab.analyses.variants:summary_arguments",
                         "one row per reconstruction variant (book/sensitivity.md)"),
    "figure": ("sbotlab.figures:figure_arguments",
               "draw any figure of the workflow from its datasets ('sbotlab figure list' names them)"),
    "book-execute": ("sbotlab.book:execute_arguments", "execute one book notebook"),
    "book-build": ("sbotlab.book:build_arguments", "build the book's HTML (execution off, warnings as errors)"),
    "digest": ("sbotlab.book:digest_arguments", "content digests of datasets (compare two runs bitwise)"),
    "check": ("sbotlab.datacheck:check_arguments",
              "read every dataset of a data folder against its contract; list the damaged ones and how to rebuild each"),
    "reference": ("sbotlab.reference:reference_arguments",
                  "write the reference record of a finished build (reference/paper/), or check one"),
    "estimate": ("sbotlab.estimate:estimate_arguments",
                 "measure a short sample of each stage and project the wall time of a scale"),
}


def resolve(target: str):
    """The function named by ``"module:function"`` (imports the module)."""
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


def load_workflow_config(path) -> dict:
    """The resolved workflow config a command was run under (JSON or YAML file), for provenance.

    A missing or unparsable file stops the command with a message and exit status 1.
    """
    if path is None:
        return {}
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"error: workflow config not found: {p}")
    import yaml

    try:
        text = p.read_text()
        loaded = json.loads(text) if p.suffix == ".json" else (yaml.safe_load(text) or {})
    except (OSError, ValueError, yaml.YAMLError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise SystemExit(f"error: cannot read workflow config {p}: {exc}") from exc
    if not isinstance(loaded, dict):
        raise SystemExit(f"error: workflow config {p} must hold a mapping, not {type(loaded).__name__}")
    return loaded


def writable_output(path) -> Path:
    """``path``, once its folder exists (made if need be) and is writable; UsageError (exit 2) otherwise."""
    p = Path(path)
    folder = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output folder {folder}: {exc.strerror}") from exc
    if not os.access(folder, os.W_OK):
        raise UsageError(f"output folder is not writable: {folder}")
    if p.exists() and p.is_dir():
        raise UsageError(f"output path is a folder: {p}")
    return p


def check_positive(args, *names, what="must be >= 1") -> None:
    """UsageError naming the first of the integer options ``names`` that is below 1."""
    for name in names:
        if getattr(args, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} {what}, got {getattr(args, name)}")


def check_seed(value, option="--seed") -> None:
    """UsageError unless ``value`` is a seed (an integer in [0, 2**32))."""
    if not is_seed(value):
        raise UsageError(f"{option} must be in [0, 2**32), got {value}")


def _command_name(argv, commands) -> str | None:
    # The command is the first word of argv that names one: only global options (and their values) precede it.
    return next((word for word in argv if word in commands), None)


def build_parser(argv=None, commands=COMMANDS, prog="sbotlab", description=None, world=True):
    """The parser, with the arguments of the command named in ``argv`` (of every command when argv is None).

    Returns (parser, {command name: its subparser}).
    """
    parser = argparse.ArgumentParser(prog=prog, description=description or __doc__.splitlines()[0])
    if world:
        parser.add_argument("--world", default=None, metavar="JSON",
                            help="WorldParams overrides for every evaluation, e.g. '{\"motor_levels\": 32}' "
                                 "(a reconstruction variant's world)")
    sub = parser.add_subparsers(dest="command", metavar="command")
    sub.required = True
    chosen = None if argv is None else _command_name(argv, commands)
    subparsers = {}
    for name, (target, help_) in commands.items():
        p = subparsers[name] = sub.add_parser(name, help=help_)
        if argv is None or name == chosen:
            p.set_defaults(func=resolve(target)(p))
    return parser, subparsers


def _use_world(text: str) -> dict:
    """Apply ``--world`` JSON overrides; UsageError naming a bad one."""
    try:
        overrides = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UsageError(f"--world is not valid JSON: {exc}") from exc
    if not isinstance(overrides, dict):
        raise UsageError(f"--world must be a JSON object of WorldParams fields, got {text!r}")
    from .evaluate import use_world

    try:
        return use_world(overrides)
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--world: {exc}") from exc


def run_command(args, prog="sbotlab") -> int:
    """Run a parsed command.  A missing, damaged or mismatched input, or an output that cannot be written, is a
    one-line message and exit status 1; a UsageError propagates to ``main``."""
    try:
        return int(args.func(args) or 0)
    except DatasetError as exc:  # a missing, damaged or incomplete input: the message names the file
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
    except OSError as exc:  # e.g. an output folder that cannot be made or written
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{prog} {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
    return 1


def main(argv=None, commands=COMMANDS, prog="sbotlab", description=None, world=True) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser, subparsers = build_parser(argv, commands, prog, description, world)
    args = parser.parse_args(argv)
    set_process_provenance(command=shlex.join([prog, *argv]))  # recorded in every dataset the command writes
    try:
        if world and args.world is not None:
            _use_world(args.world)
        return run_command(args, prog)
    except UsageError as exc:
        subparsers[args.command].error(str(exc))  # exit status 2


if __name__ == "__main__":
    sys.exit(main())
