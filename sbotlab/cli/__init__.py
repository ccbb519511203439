"""The ``sbotlab`` command line: ``sbotlab <command> [options]``.

The top layer: it imports every stage (lazily, through ``COMMANDS``) and nothing imports it.

``COMMANDS`` names every command, the function that adds its arguments (as
``"module:function"``) and its one-line help.  The function takes the
command's parser, adds the options and returns the handler; a command's
module is imported only when that command runs or its help is shown.  To add a
command, add a row here; to add an option, add one ``add_argument`` line to
the command's function.  A stage's settings are no such lines: they are read
from the workflow config, and their override options generated from the
stage's dataclass (``sbotlab.settings.sections.add_options``); a new setting is a new
field there.

A handler raises ``UsageError`` for a bad argument (the command's usage and the
message, exit status 2).  A missing, damaged or mismatched input dataset
(``sbotlab.data.io.DatasetError``) and an output that cannot be written are reported
here, in ``run_command``, as one line naming the file, with exit status 1.
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys

from sbotlab.data.io import DatasetError, set_process_provenance
from sbotlab.settings.arguments import UsageError, resolve


# name -> ("module:function", help), in the order of ``sbotlab --help``.
COMMANDS = {
    "demo": ("sbotlab.cli.demo:demo_arguments", "run one trial with a random genotype and print its record"),
    "evolve": ("sbotlab.evolution.evolve:evolve_arguments", "run (or resume) one evolutionary run, or several as one program"),
    "evolution-combine": ("sbotlab.evolution.evolve:combine_arguments", "stack per-run datasets into one"),
    "select-chunk": ("sbotlab.stages.selection:chunk_arguments",
                     "evaluate one chunk of the selection pool on the Theta_n trial set"),
    "select-merge": ("sbotlab.stages.selection:merge_arguments",
                     "merge the selection chunks and choose the controller"),
    "race-sample": ("sbotlab.stages.selection:race_sample_arguments",
                    "race one chunk of this pool at another scale's selection settings (for the estimate)"),
    "posteval": ("sbotlab.stages.posteval:posteval_arguments",
                 "post-evaluate the chosen controller on Theta_8 (Fig. 4)"),
    "snapshots": ("sbotlab.stages.posteval:snapshots_arguments",
                  "record trials of the chosen controller for Fig. 3"),
    "noise-sweep": ("sbotlab.stages.noise:sweep_arguments", "the noise sweep of Fig. 5 on the selected controller"),
    "noise-breakdown": ("sbotlab.stages.noise:breakdown_arguments",
                        "symmetric success with only motor, sensor or initial noise scaled"),
    "traces": ("sbotlab.stages.phases:traces_arguments",
               "record full traces of the selected controller (asymmetric and symmetric starts)"),
    "phases": ("sbotlab.stages.phases:phases_arguments",
               "behavioural phases, oscillation, activations and symmetry breaking"),
    "robot-tests": ("sbotlab.stages.robot_tests:robot_tests_arguments",
                    "the real-robot test protocol (Table 1) on the selected controller"),
    "scalability": ("sbotlab.stages.scalability:scalability_arguments",
                    "the selected controller cloned onto N robots: do they still assemble, into one structure?"),
    "swarm-select": ("sbotlab.stages.swarm_selection:swarm_select_arguments",
                     "choose the controller evolved for N robots on N-robot trials (section 6's rule)"),
    "pool-roles": ("sbotlab.stages.sensitivity:pool_roles_arguments",
                   "role ratios of the top selection-pool members, and which are tied"),
    "run-findings": ("sbotlab.stages.findings:run_findings_arguments",
                     "every run's best genotype at several generations: success, roles, noise, RA phase"),
    "role-map": ("sbotlab.stages.findings:role_map_arguments",
                 "who grips over a grid of start conditions with noise off, and how often noise changes it"),
    "variants-summary": ("sbotlab.stages.sensitivity:summary_arguments",
                         "one row per reconstruction variant (book/sensitivity.md)"),
    "figure": ("sbotlab.plots.figures:figure_arguments",
               "draw any figure of the workflow from its datasets ('sbotlab figure list' names them)"),
    "book-execute": ("sbotlab.book.commands:execute_arguments", "execute one book notebook"),
    "book-build": ("sbotlab.book.commands:build_arguments", "build the book's HTML (execution off, warnings as errors)"),
    "digest": ("sbotlab.book.commands:digest_arguments", "content digests of datasets (compare two runs bitwise)"),
    "check": ("sbotlab.tools.datacheck:check_arguments",
              "read every dataset of a data folder against its contract; list the damaged ones and how to rebuild each"),
    "reference": ("sbotlab.book.reference:reference_arguments",
                  "write the reference record of a finished build (reference/paper/), or check one"),
    "estimate": ("sbotlab.tools.estimate:estimate_arguments",
                 "measure a short sample of each stage and project the wall time of a scale"),
}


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
    from sbotlab.engine.evaluate import use_world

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
