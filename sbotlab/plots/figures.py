"""Every figure the workflow draws, in one table: ``sbotlab figure ID DATASET... --out PATH``.

``FIGURES`` maps a figure's ID to its plotting function and the datasets it
is drawn from.  The ID is the name of the file the workflow writes:
``figures/<scale>/<ID>.png`` with a PDF beside it, or ``<ID>.gif`` for an
animation.  The paper's figures keep their paper IDs (``fig3``, ``fig4a``,
``fig4b``, ``fig5``); the Table 1 comparison and every figure of our own are
``sbotlab-<name>``.

One convention for all of them:

* ``plot_*(dataset, config) -> matplotlib Figure`` (written as PNG + PDF by
  ``plots.common.save_figure``);
* ``animate_*(dataset, config) -> plots.common.Animation`` (written as a GIF
  by ``plots.common.save_animation``).

A figure of several datasets takes them in the order the entry lists them,
then ``config``: the resolved workflow config (``--workflow-config``), else
the one stored in the first dataset.  Functions are named ``"module:function"``
and imported only when a figure is drawn, so reading the table (as the
Snakefile does) imports no plotting library.  To add a figure: write the
function, add one row here and one to the figure map in docs/figures.md
(``tests/test_figures.py`` checks that the two agree); the workflow picks it
up.  It draws the figures of one dataset in one job, rule
``figures_<dataset>`` (``groups``, ``workflow/rules/figures.smk``): one
process's imports and one read of the dataset for all of them, where a job
per figure paid both for each.

The book calls the plotting functions themselves, not this command.
"""
from __future__ import annotations

from dataclasses import dataclass

from sbotlab.data import contracts
from sbotlab.data.contracts import Contract
from sbotlab.settings.arguments import UsageError, load_workflow_config, resolve, writable_output


@dataclass(frozen=True)
class FigureSpec:
    plot: str  # "module:function": plot_*(dataset..., config) -> Figure, or animate_*(...) -> Animation
    datasets: tuple[Contract, ...]
    help: str
    paper: str = ""  # the paper's figure or table it reproduces ("" for a figure of our own)

    @property
    def function_name(self) -> str:
        return self.plot.partition(":")[2]

    @property
    def is_animation(self) -> bool:
        return self.function_name.startswith("animate_")

    @property
    def suffixes(self) -> tuple[str, ...]:
        """The files a figure is written as: PNG + PDF, or a GIF for an animation."""
        return (".gif",) if self.is_animation else (".png", ".pdf")


def _figure(plot, datasets, help, paper=""):
    return FigureSpec(plot, tuple(datasets), help, paper)


_P = "sbotlab.plots."
RULE_PREFIX = "figures_"  # the workflow's rule for the figures of dataset D is figures_D (rule_name)
FIGURES: dict[str, FigureSpec] = {
    # the paper's figures
    "fig3": _figure(_P + "trial:plot_snapshots", [contracts.SNAPSHOTS],
                    "snapshots of a successful trial", "Fig. 3"),
    "fig4a": _figure(_P + "posteval:plot_success_rate", [contracts.POSTEVAL],
                     "success rate per duplet, asymmetric and symmetric starts", "Fig. 4a"),
    "fig4b": _figure(_P + "posteval:plot_role_ratio", [contracts.POSTEVAL],
                     "role ratio per duplet, asymmetric and symmetric starts", "Fig. 4b"),
    "fig5": _figure(_P + "noise:plot_noise_sweep", [contracts.NOISE_SWEEP],
                    "mean fitness and success rate against the noise factor", "Fig. 5"),
    "sbotlab-robot-tests-attempts": _figure(_P + "robot_tests:plot_attempts", [contracts.ROBOT_TESTS],
                                            "attempts to connect per condition, beside the paper's Table 1",
                                            "Table 1"),
    # figures of our own
    "sbotlab-evolution-curves": _figure(_P + "evolution:plot_evolution_curves", [contracts.EVOLUTION],
                                        "best and mean fitness of every run by generation"),
    "sbotlab-run-table": _figure(_P + "evolution:plot_run_table", [contracts.EVOLUTION],
                                 "one row per run: best fitness, first generation with F = 100"),
    "sbotlab-selection-pool": _figure(_P + "posteval:plot_selection", [contracts.SELECTION],
                                      "the selection pool's mean fitness by generation, the chosen member"),
    "sbotlab-posteval-heatmaps": _figure(_P + "posteval:plot_heatmaps", [contracts.POSTEVAL],
                                         "success rate and which robot grips over (alpha, beta)"),
    "sbotlab-snapshots-failure": _figure(_P + "trial:plot_snapshots_failure", [contracts.SNAPSHOTS],
                                         "Fig. 3's panels for the recorded failed trial"),
    "sbotlab-trial-success": _figure(_P + "trial:animate_trial_success", [contracts.SNAPSHOTS],
                                     "the successful trial animated"),
    "sbotlab-trial-failure": _figure(_P + "trial:animate_trial_failure", [contracts.SNAPSHOTS],
                                     "the failed trial animated"),
    "sbotlab-phases-durations": _figure(_P + "phases:plot_durations", [contracts.PHASES],
                                        "phase durations, RA skips and the RA heading oscillation"),
    "sbotlab-phases-activation": _figure(_P + "phases:plot_activation", [contracts.PHASES],
                                         "mean neuron activation by role and phase"),
    "sbotlab-phases-example": _figure(_P + "phases:plot_example", [contracts.PHASES],
                                      "every neuron of both robots in one trial, phases shaded"),
    "sbotlab-phases-symmetry": _figure(_P + "phases:plot_symmetry", [contracts.PHASES],
                                       "symmetry breaking of the hidden states, role predictability"),
    "sbotlab-robot-tests-sweep": _figure(_P + "robot_tests:plot_sweep", [contracts.ROBOT_TESTS],
                                         "robot-test outcomes against the perception profile's strength"),
    "sbotlab-robot-tests-recovery-i1": _figure(_P + "robot_tests:animate_recovery_i1", [contracts.ROBOT_TESTS],
                                               "a recovery after an I1 inaccuracy, animated"),
    "sbotlab-robot-tests-recovery-i2": _figure(_P + "robot_tests:animate_recovery_i2", [contracts.ROBOT_TESTS],
                                               "a recovery after an I2 inaccuracy, animated"),
    "sbotlab-scalability-success": _figure(_P + "scalability:plot_success", [contracts.SCALABILITY],
                                           "N robots: one structure, any grip and the largest structure against N"),
    "sbotlab-scalability-shapes": _figure(_P + "scalability:plot_shapes", [contracts.SCALABILITY],
                                          "N robots: the final structures' shapes for N = 3 and N = 4"),
    "sbotlab-scalability-structure": _figure(_P + "scalability:animate_structure", [contracts.SCALABILITY],
                                             "N robots forming a structure, animated"),
    "sbotlab-scalability-failure": _figure(_P + "scalability:animate_failure", [contracts.SCALABILITY],
                                           "N robots not forming one structure, animated"),
    "sbotlab-role-map": _figure(_P + "roles:plot_role_map", [contracts.ROLE_MAP],
                                "who grips over the start distance with noise off, and what decides the role"),
    "sbotlab-run-findings": _figure(_P + "roles:plot_run_findings", [contracts.RUN_FINDINGS],
                                    "every run's best controller: symmetric success x asymmetric role ratio"),
    "sbotlab-variants-noise": _figure(_P + "variants:plot_noise_curves", [contracts.VARIANTS_SUMMARY],
                                      "symmetric success against noise, one line per reconstruction variant"),
}


def spec(figure_id: str) -> FigureSpec:
    """The table's entry for ``figure_id``; KeyError naming the known IDs otherwise."""
    try:
        return FIGURES[figure_id]
    except KeyError:
        raise KeyError(f"unknown figure {figure_id!r}; known: {', '.join(FIGURES)}") from None


def ids(animations: bool | None = None) -> list[str]:
    """The figure IDs, in the table's order; only animations (True) or only still figures (False)."""
    return [i for i, s in FIGURES.items() if animations is None or s.is_animation == animations]


def output_files(figure_id: str) -> list[str]:
    """The file names (in ``figures/<scale>/``) the workflow writes for ``figure_id``."""
    return [figure_id + suffix for suffix in spec(figure_id).suffixes]


def groups() -> dict[str, list[str]]:
    """The figure IDs by the datasets they are drawn from, in the table's order, each group named by its
    datasets' file stems (``posteval``, ``noise_sweep``): the workflow draws a group in one job."""
    out: dict[str, list[str]] = {}
    for figure_id, entry in FIGURES.items():
        out.setdefault("_".join(c.path.removesuffix(".nc") for c in entry.datasets), []).append(figure_id)
    return out


def rule_name(figure_id: str) -> str:
    """The workflow rule whose job draws ``figure_id``: ``figures_<group>`` (``groups``)."""
    spec(figure_id)
    return next(f"{RULE_PREFIX}{name}" for name, members in groups().items() if figure_id in members)


def dataset_paths(figure_id: str, data_dir: str) -> list[str]:
    """The datasets ``figure_id`` is drawn from, as paths in ``data_dir`` (the workflow's ``data/<scale>``)."""
    return [f"{data_dir}/{c.path}" for c in spec(figure_id).datasets]


def draw(figure_id: str, datasets, config=None):
    """The Figure (or Animation) of ``figure_id`` drawn from the dataset objects ``datasets``."""
    return resolve(spec(figure_id).plot)(*datasets, config)


def make_figure(figure_id: str, inputs, out, config=None) -> list:
    """Open ``inputs`` under their contracts, draw ``figure_id`` and write it to ``out`` atomically.

    A still figure is written as ``out`` (PNG) with a PDF beside it, an animation as a GIF.
    Returns the written paths.
    """
    return make_figures([figure_id], inputs, [out], config)


def make_figures(figure_ids, inputs, outs, config=None) -> list:
    """Open ``inputs`` once, under their contracts, and draw each of ``figure_ids`` (all drawn from the same
    datasets) to its path in ``outs`` atomically, as ``make_figure`` does.  Returns the written paths."""
    from sbotlab.data.io import dataset_config
    from sbotlab.plots.common import save_animation, save_figure

    datasets = [contract.load(path) for contract, path in zip(check_group(figure_ids, len(inputs)), inputs)]
    config = config or dataset_config(datasets[0])
    written = []
    for figure_id, out in zip(figure_ids, outs, strict=True):
        drawn = draw(figure_id, datasets, config)
        written += [save_animation(drawn, out)] if spec(figure_id).is_animation else save_figure(drawn, out)
    return written


def check_group(figure_ids, n_inputs: int) -> tuple:
    """The contracts of the datasets that all of ``figure_ids`` are drawn from, given ``n_inputs`` of them;
    ValueError naming the figures if they are drawn from different datasets, or the count is not theirs."""
    first = spec(figure_ids[0]).datasets
    for figure_id in figure_ids:
        if spec(figure_id).datasets != first:
            raise ValueError(f"figures {figure_ids[0]!r} and {figure_id!r} are drawn from different datasets "
                             "(one command draws figures of the same datasets)")
    if n_inputs != len(first):
        raise ValueError(f"figure {figure_ids[0]!r} takes {len(first)} dataset(s) "
                         f"({', '.join(c.path for c in first)}), got {n_inputs}")
    return first


def figure_arguments(p):
    p.add_argument("name", metavar="ID", help="figure to draw, or several drawn from the same datasets, comma-separated "
                   "(with --out-dir); 'list' prints every ID with its dataset(s)")
    p.add_argument("inputs", nargs="*", metavar="DATASET")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--out", help="output path: .png (a .pdf is written beside it), or .gif for an animation")
    where.add_argument("--out-dir", help="output folder: each figure is written there under its ID (ID.png + ID.pdf, "
                       "or ID.gif)")
    p.add_argument("--workflow-config", default=None, help="resolved workflow config, for captions")
    return run


def run(args) -> int:
    if args.name == "list":
        for figure_id, entry in FIGURES.items():
            datasets = " ".join(c.path for c in entry.datasets)
            paper = f" ({entry.paper})" if entry.paper else ""
            print(f"{figure_id}: {datasets}: {entry.help}{paper}")
        return 0
    names = args.name.split(",")
    for name in names:
        if name not in FIGURES:
            raise UsageError(f"unknown figure {name!r}; 'sbotlab figure list' names them")
    if len(set(names)) != len(names):
        raise UsageError(f"figure: {args.name!r} names a figure twice")
    if not args.inputs or not (args.out or args.out_dir):
        raise UsageError("figure: give the input dataset(s) and --out (or --out-dir)")
    try:
        check_group(names, len(args.inputs))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    if args.out:
        if len(names) > 1:
            raise UsageError("figure: several IDs are written with --out-dir, not --out")
        entry = FIGURES[names[0]]
        wanted = entry.suffixes[0]
        if not args.out.endswith(wanted):
            raise UsageError(f"figure {names[0]!r} is written as {' + '.join(entry.suffixes)}: --out must end in {wanted}")
        outs = [writable_output(args.out)]
    else:
        outs = [writable_output(f"{args.out_dir}/{output_files(name)[0]}") for name in names]
    config = load_workflow_config(args.workflow_config)
    for path in make_figures(names, args.inputs, outs, config):
        print(f"wrote {path}")
    return 0
