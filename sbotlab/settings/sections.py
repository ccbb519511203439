"""Typed, frozen settings of each workflow stage, read from the resolved config.

One frozen dataclass per section of ``config/scales/*.yaml``.  Each field
declared with :func:`sbotlab.settings.config.knob` is one key of its section: its type
is the annotation, its command-line help the field's metadata.  A field whose
type is a dataclass is embedded: its own knobs are keys of the same section
(``EvolutionConfig.ga`` is a :class:`GAParams`, whose fields
``population`` ... ``mutation_sigma`` are ``evolution`` keys).

The values live only in the scale files, the ranges only in
``workflow/schemas/config.schema.yaml`` and the cross-checks in
:func:`sbotlab.settings.config.check`; these classes hold no defaults.
``from_config(cfg)`` reads a stage's section from a resolved config and fails
naming an unknown or missing key.

A command that runs a stage calls :func:`add_options` on its parser and
:func:`from_args` on its arguments: ``--workflow-config FILE`` (the resolved
config the workflow writes, ``data/<scale>/config.json``) or, without it,
``--scale`` (default quick) supplies the settings, and one option per knob,
generated here (``trials_per_duplet`` -> ``--trials-per-duplet``), overrides a
value for a run by hand, checked by the same schema.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import typing
from dataclasses import dataclass
from typing import ClassVar, Literal

from sbotlab.data import paper
from sbotlab.data.genotype import GENE_RANGE, GENOTYPE_LENGTH
from sbotlab.settings import config as workflow_config
from sbotlab.settings.config import BATCH_EVOLUTION_KEYS, ConfigError, knob


@dataclass(frozen=True)
class GAParams:
    """The GA's settings.  The fields declared with ``knob`` are keys of the config's ``evolution`` section
    (``EvolutionConfig`` embeds this class; ``sbotlab.evolution.ga`` runs it); the others are the genotype's fixed layout."""

    population: int = knob("genotypes per generation (n_parents x copies)", default=paper.POPULATION)
    n_parents: int = knob("best genotypes of a generation that reproduce", default=paper.N_PARENTS)
    copies: int = knob("copies of each parent in the next generation (the first unchanged)", default=paper.COPIES)
    mutation_rate: float = knob("probability that a copy's gene gets a Gaussian offset", default=paper.MUTATION_RATE)
    # 0.5: the sensitivity study's pick; the paper gives no value (book/reconstruction.md)
    mutation_sigma: float = knob("standard deviation of the Gaussian offset", default=0.5)
    gene_range: float = GENE_RANGE
    n_genes: int = GENOTYPE_LENGTH

    def __post_init__(self):
        if self.n_parents < 1 or self.copies < 1:
            raise ValueError("n_parents and copies must be positive")
        if self.n_parents * self.copies != self.population:
            raise ValueError(
                f"n_parents x copies must equal the population: {self.n_parents} x {self.copies} != {self.population}"
            )
        if not 0.0 <= self.mutation_rate <= 1.0:
            raise ValueError(f"mutation_rate must be in [0, 1], got {self.mutation_rate}")
        if not self.mutation_sigma > 0:
            raise ValueError(f"mutation_sigma must be positive, got {self.mutation_sigma}")


class _Stage:
    """What every stage dataclass shares: its config section, read, checked and written back."""

    SECTION: ClassVar[str]

    @classmethod
    def knobs(cls) -> list[tuple[str, type, str, str | None]]:
        """(key, type, help, embedding field or None) of every key of the section, in field order."""
        return _knobs(cls)

    @classmethod
    def keys(cls) -> list[str]:
        return [key for key, *_ in cls.knobs()]

    @classmethod
    def from_config(cls, cfg: dict):
        """The stage's settings from a resolved workflow config; ConfigError naming a missing section or key."""
        if cls.SECTION not in cfg:
            raise ConfigError(f"the config has no {cls.SECTION!r} section")
        return cls.from_section(cfg[cls.SECTION])

    @classmethod
    def from_section(cls, values: dict):
        """The stage's settings from its section's values, checked by the schema and the cross-checks."""
        if not isinstance(values, dict):
            raise ConfigError(f"config section {cls.SECTION!r} must be a mapping, got {type(values).__name__}")
        keys = cls.keys()
        problems = [f"{cls.SECTION}.{k} is not a key of this section (keys: {', '.join(keys)})"
                    for k in sorted(set(values) - set(keys))]
        problems += [f"{cls.SECTION}.{k} is missing" for k in keys if k not in values]
        if problems:
            raise ConfigError("; ".join(problems))
        workflow_config.check_section(cls.SECTION, values)
        workflow_config.check({cls.SECTION: values})
        hints = typing.get_type_hints(cls)
        built = {}
        for f in dataclasses.fields(cls):
            kind = hints[f.name]
            if dataclasses.is_dataclass(kind):
                built[f.name] = kind(**{k: _typed(t, values[k]) for k, t, _, _ in _knobs(kind)})
            else:
                built[f.name] = _typed(kind, values[f.name])
        return cls(**built)

    def replace(self, **changes):
        """A copy with ``changes`` (config keys, embedded ones included), checked as ``from_section`` checks."""
        return self.from_section({**self.section(), **changes})

    def section(self) -> dict:
        """The settings as their config section (embedded knobs flattened, tuples as lists)."""
        out = {}
        for key, _, _, embedding in self.knobs():
            value = getattr(getattr(self, embedding) if embedding else self, key)
            out[key] = list(value) if isinstance(value, tuple) else value
        return out


def _knobs(cls) -> list[tuple[str, type, str, str | None]]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        if dataclasses.is_dataclass(kind):
            out += [(key, t, help_, f.name) for key, t, help_, _ in _knobs(kind)]
        elif "help" in f.metadata:
            out.append((f.name, kind, f.metadata["help"], None))
        elif issubclass(cls, _Stage):
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with sbotlab.settings.config.knob(help)")
    return out


def _typed(kind, value):
    """``value`` as the annotation says where JSON and YAML blur it: an integer for a float, a list for a tuple."""
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if typing.get_origin(kind) is tuple:
        item = typing.get_args(kind)[0]
        return tuple(_typed(item, v) for v in value)
    return value


# ---------------------------------------------------------------- the stages


@dataclass(frozen=True)
class EvolutionConfig(_Stage):
    """Section ``evolution``: the GA's runs (sections 4-5)."""

    SECTION: ClassVar[str] = "evolution"
    runs: int = knob("evolutionary runs, seeded 1..runs")
    generations: int = knob("generations per run")
    ga: GAParams = dataclasses.field()
    theta_n: int = knob("each genotype's trials start from the duplets of Theta_n ...")
    trials_per_duplet: int = knob("... each this many times")
    noise_scale: float = knob("factor on every noise term of the simulation")
    checkpoint_every: int = knob("generations between checkpoints")
    batch_runs: bool = knob("evolve all runs in one job, evaluated together (bitwise the same runs)")

    @classmethod
    def run_keys(cls) -> list[str]:
        """The keys one run depends on: all but the run count and its scheduling."""
        return [k for k in cls.keys() if k not in BATCH_EVOLUTION_KEYS]


@dataclass(frozen=True)
class SelectionConfig(_Stage):
    """Section ``selection``: the pool of best genotypes re-evaluated on Theta_n (section 6)."""

    SECTION: ClassVar[str] = "selection"
    first_generation: int = knob("first generation (0-based) whose best genotype joins the pool")
    stride: int = knob("every stride-th generation from first_generation on")
    theta_n: int = knob("the pool's trials start from the duplets of Theta_n ...")
    trials_per_duplet: int = knob("... each this many times")
    chunks: int = knob("parallel jobs the pool is split into")
    seed: int = knob("seed of the selection's trials")
    method: Literal["racing", "exhaustive"] = knob(
        "racing: drop members whose upper bound falls below the best lower bound after each slice of trials; "
        "exhaustive: every member on every trial (the paper)")
    race_first: int = knob("racing: repeats per duplet in the first slice; slices then double")
    race_z: float = knob("racing: confidence bounds at mean +- race_z standard errors")


@dataclass(frozen=True)
class PostevalConfig(_Stage):
    """Section ``posteval``: the chosen controller on Theta_n (section 6.2, Fig. 4)."""

    SECTION: ClassVar[str] = "posteval"
    theta_n: int = knob("trials start from the duplets of Theta_n ...")
    trials_per_duplet: int = knob("... each this many times")
    max_collisions: int = knob("a trial ends (failed) at this many penalised collisions; 1: the paper's binary criterion")
    seed: int = knob("seed of the post-evaluation's trials")


@dataclass(frozen=True)
class SnapshotsConfig(_Stage):
    """Section ``snapshots``: recorded trials to pick Fig. 3's from."""

    SECTION: ClassVar[str] = "snapshots"
    trials_per_duplet: int = knob("recorded trials per Theta_8 duplet")
    seed: int = knob("seed of the recorded trials")


@dataclass(frozen=True)
class RaceSampleConfig(_Stage):
    """Section ``race_sample``: the estimate's sample of raced selection (one chunk, another scale's settings)."""

    SECTION: ClassVar[str] = "race_sample"
    of: Literal["test", "quick", "paper"] = knob("the scale whose selection settings (and chunk size) are raced")


@dataclass(frozen=True)
class PoolRolesConfig(_Stage):
    """Section ``pool_roles``: role ratios of the best selection-pool members (sensitivity chapter)."""

    SECTION: ClassVar[str] = "pool_roles"
    top: int = knob("best selection-pool members post-evaluated (the chosen one first)")


@dataclass(frozen=True)
class RunFindingsConfig(_Stage):
    """Section ``run_findings``: the findings of section 6.2 on every run's best genotype at several generations."""

    SECTION: ClassVar[str] = "run_findings"
    stride: int = knob("every stride-th generation of each run (and its last) is read")
    trials_per_duplet: int = knob("post-evaluation trials per duplet of each controller")
    noise_levels: tuple[float, ...] = knob("noise factors of each controller's short noise sweep")
    noise_trials: int = knob("trials per condition and level of the short noise sweep")
    ra_trials: int = knob("recorded trials per controller for the role-allocation phase, half symmetric")
    seed: int = knob("seed of the controllers' post-evaluation, noise-sweep and recorded trials")


@dataclass(frozen=True)
class RoleMapConfig(_Stage):
    """Section ``role_map``: who grips over a grid of start conditions with every noise term off."""

    SECTION: ClassVar[str] = "role_map"
    distance_steps: int = knob("start distances on the grid, 25 to 30 cm inclusive")
    offset_steps: int = knob("orientation offsets of each robot on the grid, -5 to 5 degrees inclusive")
    noise_starts: int = knob("fixed starts per duplet for the noise test")
    noise_repeats: int = knob("noisy trials per fixed start")
    seed: int = knob("seed of the grid's and the noise test's trials")


@dataclass(frozen=True)
class NoiseConfig(_Stage):
    """Section ``noise``: the noise sweep of Fig. 5 and its breakdown."""

    SECTION: ClassVar[str] = "noise"
    levels: tuple[float, ...] = knob("noise factors, each once, e.g. 0 0.01 0.1 1")
    trials: int = knob("trials per condition (or component) and level")
    seed: int = knob("seed of the noise trials")


@dataclass(frozen=True)
class PhasesConfig(_Stage):
    """Section ``phases``: the recorded traces the phase analysis reads (sections 6.1-6.2)."""

    SECTION: ClassVar[str] = "phases"
    trials: int = knob("traced trials, half asymmetric and half symmetric")
    seed: int = knob("seed of the traced trials")


@dataclass(frozen=True)
class RobotTestsConfig(_Stage):
    """Section ``robot_tests``: Table 1's protocol in simulation (section 6.1)."""

    SECTION: ClassVar[str] = "robot_tests"
    trials_per_duplet: int = knob("trials per Theta_8 duplet, per condition and per sweep strength")
    seed: int = knob("seed of the robot-test trials")
    time_cap: int = knob("steps (0.2 s); a trial still running then is unresolved")
    lost_steps: int = knob("steps out of camera range that fail a trial; 0: never")
    max_attempts: int = knob("grip attempts classed per trial")
    conditions: dict = knob("name -> {distance, profile, table1, reposition_gap}")
    profiles: dict = knob("name -> perturbations of the nominal sensors")
    sweep: dict = knob("{profile, strengths}: one profile from nominal to a multiple of its perturbations")



@dataclass(frozen=True)
class ScalabilityConfig(_Stage):
    """Section ``scalability``: the chosen controller cloned onto N robots (section 7's open question).

    A trial's time cap is the robot-test protocol's (``RobotTestsConfig.time_cap``), read from that section.
    """

    SECTION: ClassVar[str] = "scalability"
    n_robots: tuple[int, ...] = knob("numbers of robots, e.g. 2 3 4 6")
    trials: int = knob("trials per number of robots")
    spacing: tuple[float, ...] = knob("low and high cm between ring neighbours (uniform, one draw per trial)")
    seed: int = knob("seed of the trials' starts and noise")

@dataclass(frozen=True)
class SwarmEvolutionConfig(_Stage):
    """Section ``swarm_evolution``: the controller evolved for N robots, selected and tested as the cloned one is.

    The GA's other settings (population, mutation, Theta_n, noise, checkpoints) are section ``evolution``'s.
    """

    SECTION: ClassVar[str] = "swarm_evolution"
    n_robots: tuple[int, ...] = knob("robot counts to evolve for, e.g. 3 4 (none: no study)")
    runs: int = knob("evolutionary runs per robot count")
    generations: int = knob("generations per run")
    first_generation: int = knob("first generation of the selection pool")
    stride: int = knob("every stride-th generation's best genotype is in the pool")
    repeats: int = knob("selection trials: the N-robot evolution trial set this many times")
    seed: int = knob("seed of the selection trials")


@dataclass(frozen=True)
class Variant:
    """One reconstruction variant: its name, description and overrides of the other sections."""

    name: str
    description: str
    overrides: dict


@dataclass(frozen=True)
class VariantsConfig:
    """Section ``variants``: name -> overrides (sbotlab/settings/variants.py resolves and checks each one)."""

    SECTION: ClassVar[str] = "variants"
    variants: tuple[Variant, ...]

    @classmethod
    def from_config(cls, cfg: dict) -> VariantsConfig:
        from sbotlab.settings import variants

        resolved = variants.resolve(cfg)  # ValueError naming a bad name or key
        return cls(tuple(Variant(name, v["variant"]["description"], (cfg.get(cls.SECTION) or {})[name] or {})
                         for name, v in resolved.items()))

    @property
    def names(self) -> list[str]:
        return [v.name for v in self.variants]


# ---------------------------------------------------------------- command line


@dataclass(frozen=True)
class Uses:
    """A stage a command reads, and which of its keys (all by default) the command's options may override."""

    stage: type
    keys: tuple[str, ...]


def uses(stage, *keys: str) -> Uses:
    """``stage``'s settings, with options for ``keys`` only (all of its keys when none are named)."""
    unknown = sorted(set(keys) - set(stage.keys()))
    if unknown:
        raise TypeError(f"{stage.__name__} has no key {', '.join(unknown)}")
    return Uses(stage, tuple(keys) or tuple(stage.keys()))


def _as_uses(spec) -> Uses:
    return spec if isinstance(spec, Uses) else uses(spec)


def _json_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not valid JSON: {exc}") from exc


def _option(kind) -> dict:
    """argparse keywords for a knob of type ``kind``."""
    if kind is bool:
        return {"action": argparse.BooleanOptionalAction}
    if typing.get_origin(kind) is Literal:
        return {"choices": typing.get_args(kind)}
    if typing.get_origin(kind) is tuple:
        return {"type": typing.get_args(kind)[0], "nargs": "+"}
    if kind in (int, float, str):
        return {"type": kind}
    return {"type": _json_value, "metavar": "JSON"}


def add_options(parser, *stages) -> None:
    """``--workflow-config``, ``--scale`` and one override option per knob of the ``stages`` a command reads."""
    from sbotlab.settings.config import SCALES

    parser.add_argument("--workflow-config", default=None, metavar="FILE",
                        help="resolved workflow config (data/<scale>/config.json) to read the settings from; "
                             "embedded in the output for provenance")
    parser.add_argument("--scale", choices=SCALES, default="quick",
                        help="without --workflow-config: the scale file (config/scales/SCALE.yaml) to read the "
                             "settings from (default: %(default)s)")
    group = parser.add_argument_group("settings (default: the config's value)")
    for spec in map(_as_uses, stages):
        for key, kind, help_, _ in spec.stage.knobs():
            if key in spec.keys:
                group.add_argument("--" + key.replace("_", "-"), dest=key, default=None,
                                   help=f"{help_} ({spec.stage.SECTION}.{key})", **_option(kind))


def from_args(args, *stages):
    """(settings of each of ``stages``, the config they came from) for a command's parsed ``args``.

    The config is the ``--workflow-config`` file, or the ``--scale`` file
    resolved; options given on the command line override its values, checked
    by the schema and each section's cross-checks (not those between sections
    the command does not read: ``evolve --generations 3`` by hand needs no
    selection that fits).  The config returned (to embed in the outputs) has
    the overrides merged in.  A bad value is a UsageError naming the key.
    """
    from sbotlab.settings.arguments import UsageError, load_workflow_config

    if args.workflow_config is not None:
        cfg = load_workflow_config(args.workflow_config)
    else:
        cfg = workflow_config.resolve({"scale": args.scale}, scales_dir=workflow_config.ROOT / "config" / "scales")
    try:
        for spec in map(_as_uses, stages):
            section = spec.stage.SECTION
            given = {k: getattr(args, k) for k in spec.keys if getattr(args, k, None) is not None}
            if given:
                workflow_config.check_section(section, given)
                cfg = {**cfg, section: {**cfg.get(section, {}), **given}}
        return [_as_uses(spec).stage.from_config(cfg) for spec in stages], cfg
    except ConfigError as exc:
        raise UsageError(str(exc)) from exc
