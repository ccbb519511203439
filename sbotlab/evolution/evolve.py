"""One evolutionary run (sections 4-5), resumable, stored as an xarray dataset.

``sbotlab evolve --seed N --generations G --out run.nc`` evolves a population
with the paper's GA.  Every genotype of a generation is evaluated on the
same 40 trials (the 10 duplets of Theta_4, 4 times each), keyed by
(seed, generation): common random numbers, so selection compares genotypes
on equal conditions.  A checkpoint is written atomically every K
generations; running the same command again after a kill resumes from it,
and the final dataset is bitwise equal to an uninterrupted run's.

``sbotlab evolve --seed 1 2 3 --out a.nc b.nc c.nc`` evolves several runs as
one program (``evolution.batch_runs``): each generation evaluates all runs'
populations in one engine batch, and each run is bitwise the run evolved alone.

``--n-robots N`` (N > 2) evolves the same network for N robots in the N-robot
world (``sbotlab.engine.swarm``): each genotype's trials are
``swarm.evolution_starts`` of (seed, N, generation) on Theta_n (every
combination of Theta_n for N robots, repeated to at least 40 trials), its
fitness the N-robot generalisation of eqs. 4-7 (``fitness.swarm_trial_fitness``);
``trials_per_duplet`` does not apply.  Checkpoints and resuming work as for two.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from sbotlab.data import contracts, io
from sbotlab.data.seeds import is_seed
from sbotlab.engine import orientations
from sbotlab.engine.ctrnn import GENOTYPE_LENGTH
from sbotlab.evolution import ga
from sbotlab.settings import sections
from sbotlab.settings.arguments import UsageError, load_workflow_config, writable_output
from sbotlab.settings.sections import EvolutionConfig

F_MAX = 100.0
# A genotype "reached F = 100" when its mean over the trials is 100 up to float rounding.
F_MAX_TOL = 1e-9


@dataclass(frozen=True)
class RunConfig:
    """One evolutionary run: its seed and the evolution stage's settings."""

    seed: int
    evolution: EvolutionConfig
    n_robots: int = 2  # robots in each trial: 2 is section 5's world, more the N-robot world

    def __post_init__(self):
        if not is_seed(self.seed):
            raise ValueError(f"seed must be in [0, 2**32), got {self.seed}")
        if isinstance(self.n_robots, bool) or int(self.n_robots) != self.n_robots or self.n_robots < 2:
            raise ValueError(f"n_robots must be an integer >= 2, got {self.n_robots!r}")

    @property
    def generations(self) -> int:
        return self.evolution.generations

    def ga_params(self) -> ga.GAParams:
        return self.evolution.ga

    def as_dict(self) -> dict:
        """The settings the run depends on, as its datasets and checkpoint record them: the seed and the
        evolution section less the run count and scheduling."""
        section = self.evolution.section()
        settings = {"seed": self.seed, **{k: section[k] for k in EvolutionConfig.run_keys()}}
        if self.n_robots != 2:  # two-robot runs keep section 5's record, which names no robot count
            settings["n_robots"] = int(self.n_robots)
        return settings


def run_configs(evolution: EvolutionConfig, seeds, n_robots: int = 2) -> list[RunConfig]:
    return [RunConfig(int(seed), evolution, n_robots) for seed in seeds]


def generation_trials(cfg: RunConfig, generation: int):
    from sbotlab.engine.evaluate import make_trials

    evo = cfg.evolution
    return make_trials(cfg.seed, orientations.duplets(evo.theta_n), evo.trials_per_duplet, stream=(generation,))


def generation_fitness(runs, populations) -> list[tuple[np.ndarray, int]]:
    """(mean fitness per genotype, trial-steps simulated) of each run's population at its current generation."""
    cfg = runs[0].cfg
    if cfg.n_robots == 2:
        from sbotlab.engine.evaluate import mean_fitness_sets

        return mean_fitness_sets([(pop, generation_trials(r.cfg, r.state.generation)) for r, pop in zip(runs, populations)],
                                 cfg.evolution.noise_scale)
    from sbotlab.engine import swarm

    return [swarm.mean_fitness(pop, r.cfg.seed, r.cfg.n_robots, stream=(r.state.generation,),
                               theta_n=r.cfg.evolution.theta_n, noise_scale=r.cfg.evolution.noise_scale)
            for r, pop in zip(runs, populations)]


class History:
    """Per-generation records, grown as the run goes."""

    def __init__(self, n_genes=GENOTYPE_LENGTH):
        self.best, self.mean, self.min, self.genotypes, self.trial_steps = [], [], [], [], []
        self.n_genes = n_genes

    def add(self, population, fitness, trial_steps: int):
        i = int(ga.rank(fitness)[0])
        self.best.append(float(fitness[i]))
        self.mean.append(float(np.mean(fitness)))
        self.min.append(float(np.min(fitness)))
        self.genotypes.append(np.asarray(population[i], np.float32))
        self.trial_steps.append(int(trial_steps))

    def __len__(self):
        return len(self.best)

    def arrays(self):
        g = np.stack(self.genotypes) if self.genotypes else np.zeros((0, self.n_genes), np.float32)
        return np.array(self.best), np.array(self.mean), np.array(self.min), g, np.array(self.trial_steps, np.int64)

    @classmethod
    def from_arrays(cls, best, mean, mn, genotypes, trial_steps=None):
        """A history as saved; ``trial_steps`` None (a checkpoint older than that record): -1 for each generation."""
        h = cls(genotypes.shape[1])
        h.best, h.mean, h.min = list(map(float, best)), list(map(float, mean)), list(map(float, mn))
        h.genotypes = list(np.asarray(genotypes, np.float32))
        h.trial_steps = [-1] * len(h.best) if trial_steps is None else list(map(int, trial_steps))
        return h


def _history_vars(history: History) -> dict:
    best, mean, mn, genotypes, trial_steps = history.arrays()
    dims = ("generation",)
    return {
        "best_fitness": (dims, best, {"units": "1", "long_name": "best mean fitness F of the generation"}),
        "mean_fitness": (dims, mean, {"units": "1", "long_name": "population mean fitness"}),
        "min_fitness": (dims, mn, {"units": "1", "long_name": "worst fitness of the generation"}),
        "best_genotype": (("generation", "gene"), genotypes, {"units": "1", "long_name": "best genotype of the generation"}),
        "trial_steps": (dims, trial_steps, {"units": "1", "long_name": "trial-steps the generation simulated: "
                                            "every trial's steps until it ended (-1: not recorded)"}),
    }


def _checkpoint_dataset(cfg, state: ga.GAState, history: History, evaluated=None, fitness=None) -> xr.Dataset:
    """Everything needed to go on from ``state``, and to write the run's dataset as it stands.

    ``evaluated`` and ``fitness`` are the last evaluated generation's population
    and fitness (what the run dataset calls final), absent before generation 1.
    """
    data = {
        **_history_vars(history),
        "population": (("individual", "gene"), state.population, {"long_name": "population to evaluate next"}),
    }
    if evaluated is not None:
        data["final_population"] = (("individual", "gene"), np.asarray(evaluated, np.float32),
                                    {"long_name": "population of the last evaluated generation"})
        data["final_fitness"] = (("individual",), np.asarray(fitness, np.float64),
                                 {"long_name": "fitness of the last evaluated generation"})
    return xr.Dataset(
        data,
        coords={"generation": np.arange(len(history))},
        attrs={"next_generation": int(state.generation), "evolution_config": json.dumps(cfg.as_dict(), sort_keys=True)},
    )


class CheckpointError(io.DatasetError):
    """A checkpoint that cannot be resumed from (another configuration, inconsistent, or beyond the run's end)."""


def _resumable_keys(settings: dict) -> dict:
    """The settings a checkpoint must share with the run (all but generations and checkpoint_every)."""
    from sbotlab.settings.config import RESUMABLE_EVOLUTION_KEYS

    return {k: v for k, v in settings.items() if k not in RESUMABLE_EVOLUTION_KEYS}


def load_checkpoint(cfg: RunConfig, path: Path):
    """(GAState, History, evaluated, fitness) from a checkpoint, or None if there is none.

    A checkpoint made under other settings is refused, except for
    ``generations`` (a longer run extends it) and ``checkpoint_every``; so is
    one that does not hold a whole population of ``cfg``, or whose history
    does not fit its generation count.
    """
    if not path.exists():
        return None
    try:
        ds = contracts.load_checkpoint(path)
    except contracts.ContractError as exc:
        raise CheckpointError(f"{exc}: not a usable checkpoint of sbotlab evolve; delete it to start afresh") from exc
    except io.DatasetError as exc:  # truncated or otherwise unreadable, e.g. by a full disk under an old version
        raise CheckpointError(f"{exc}; delete the checkpoint to start this run afresh") from exc
    try:
        saved = json.loads(ds.attrs["evolution_config"])
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"checkpoint {path} has an unreadable evolution_config: {exc}") from exc
    wanted, saved = _resumable_keys(json.loads(json.dumps(cfg.as_dict()))), _resumable_keys(saved)
    differs = sorted(k for k in saved.keys() | wanted.keys() if saved.get(k) != wanted.get(k))
    if differs:
        raise CheckpointError(
            f"checkpoint {path} was made with a different configuration ({', '.join(differs)}); "
            "delete it to start afresh"
        )
    generation = int(ds.attrs["next_generation"])
    population = cfg.ga_params().population
    expected = (population, GENOTYPE_LENGTH)
    for name in ("population", "final_population"):
        if name in ds and ds[name].shape != expected:
            raise CheckpointError(
                f"checkpoint {path} holds a {name} of shape {ds[name].shape}, expected {expected} "
                f"(population {population} x {GENOTYPE_LENGTH} genes)"
            )
    lengths = {name: ds[name].shape[0] for name in ("best_fitness", "mean_fitness", "min_fitness", "best_genotype", "trial_steps")
               if name in ds}
    if set(lengths.values()) != {generation}:
        raise CheckpointError(
            f"checkpoint {path} is inconsistent: next generation {generation}, history lengths "
            + ", ".join(f"{k} {v}" for k, v in lengths.items())
        )
    if ds.best_genotype.shape[1:] != (GENOTYPE_LENGTH,):
        raise CheckpointError(f"checkpoint {path}: best_genotype has {ds.best_genotype.shape[1:]} genes, expected {GENOTYPE_LENGTH}")
    if generation > cfg.generations:
        raise CheckpointError(
            f"checkpoint {path} is at generation {generation}, beyond the {cfg.generations} generations asked for: "
            "a run can be extended, not shortened"
        )
    evaluated = fitness = None
    if "final_population" in ds and "final_fitness" in ds:
        if ds.final_fitness.shape != (population,):
            raise CheckpointError(f"checkpoint {path}: final_fitness has shape {ds.final_fitness.shape}, expected ({population},)")
        evaluated, fitness = ds.final_population.values.astype(np.float32), ds.final_fitness.values
    elif generation > 0:
        raise CheckpointError(f"checkpoint {path} lacks final_population/final_fitness (the last evaluated generation)")
    state = ga.GAState(population=ds["population"].values.astype(np.float32), generation=generation, seed=cfg.seed)
    history = History.from_arrays(ds.best_fitness.values, ds.mean_fitness.values, ds.min_fitness.values, ds.best_genotype.values,
                                  ds.trial_steps.values if "trial_steps" in ds else None)
    return state, history, evaluated, fitness


def _checkpoint_pause(tmp):
    # Test hook: hold the temporary checkpoint before the rename so a test can kill the job mid-write.
    delay = float(os.environ.get("SBOTLAB_TEST_CHECKPOINT_DELAY", "0"))
    if delay > 0:
        print(f"checkpoint-writing {tmp}", flush=True)
        time.sleep(delay)


def _hms(seconds: float) -> str:
    """H:MM:SS, hours not wrapped at 24."""
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def run_dataset(cfg: RunConfig, history: History, population, fitness) -> xr.Dataset:
    best = np.array(history.best)
    reached = best >= F_MAX - F_MAX_TOL
    return xr.Dataset(
        {
            **_history_vars(history),
            "final_population": (("individual", "gene"), population, {"units": "1", "long_name": "population of the last generation"}),
            "final_fitness": (("individual",), np.asarray(fitness, np.float64), {"units": "1", "long_name": "fitness of the last generation"}),
        },
        coords={
            "generation": ("generation", np.arange(len(history)), {"long_name": "generation (0-based)"}),
            "gene": ("gene", np.arange(GENOTYPE_LENGTH), {"long_name": "gene index (layout: sbotlab.data.genotype.LAYOUT)"}),
            "individual": ("individual", np.arange(len(population)), {"long_name": "individual of the last generation"}),
        },
        attrs={
            "reached_F100": int(reached.any()),
            "first_generation_F100": int(np.argmax(reached)) if reached.any() else -1,
            "evolution_config": json.dumps(cfg.as_dict(), sort_keys=True),
        },
    )


def evolve(cfg: RunConfig, out, checkpoint=None, log=None, workflow_config=None, progress=None) -> Path:
    """Run (or resume, or extend) one evolutionary run and write its dataset to ``out``.

    The checkpoint is written every ``checkpoint_every`` generations and at the
    end, and is kept: run again after a kill, it resumes; run again after the
    output was lost, it rewrites the output without evaluating anything; run
    with more ``generations``, it extends the run, bitwise as if it had been
    asked for that many from the start.
    """
    return evolve_runs([cfg], [out], [checkpoint], log=log, workflow_config=workflow_config, progress=progress)[0]


def _check_batch(cfgs, outs, checkpoints):
    """Paths of a batch of runs; ValueError unless the runs differ in their seed only and share no file."""
    if not cfgs:
        raise ValueError("no runs to evolve")
    if len(outs) != len(cfgs) or len(checkpoints) != len(cfgs):
        raise ValueError(f"{len(cfgs)} run(s) need as many outputs and checkpoints, got {len(outs)} and {len(checkpoints)}")
    seeds = [c.seed for c in cfgs]
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise ValueError(f"runs share a seed: {', '.join(map(str, repeated))} (each run must be a different seed)")
    settings = {json.dumps({**c.as_dict(), "seed": 0}, sort_keys=True) for c in cfgs}
    if len(settings) != 1:
        raise ValueError("the runs of one batch must have the same settings apart from their seeds")
    outs = [Path(o) for o in outs]
    checkpoints = [Path(c) if c else o.with_name(o.name + ".checkpoint.nc") for o, c in zip(outs, checkpoints)]
    for out, checkpoint in zip(outs, checkpoints):
        if out.resolve() == checkpoint.resolve():
            raise ValueError(f"the output and the checkpoint are the same file ({out}): give the checkpoint another path")
    files = [p.resolve() for p in outs + checkpoints]
    shared = sorted({str(p) for p in files if files.count(p) > 1})
    if shared:
        raise ValueError(f"runs of one batch share a file: {', '.join(shared)}")
    return outs, checkpoints


def evolve_runs(cfgs, outs, checkpoints=None, log=None, workflow_config=None, progress=None) -> list[Path]:
    """Evolve several runs as one program: every generation, all runs' populations are evaluated in one batch.

    The runs differ in their seed only.  Each keeps its own GA state, its own
    trials and random stream, checkpoint and output, exactly those of
    :func:`evolve` run on it alone: run r of a batch is bitwise run r evolved
    by itself (the engine's rows do not depend on what else is in the batch),
    so the GA stays one ask/tell loop per run, mapped over the runs.  Each
    run resumes from its own checkpoint, wherever it stands; runs that are
    already finished drop out of the batch.
    """
    cfgs = list(cfgs)
    outs, checkpoints = _check_batch(cfgs, list(outs), list(checkpoints or [None] * len(cfgs)))
    default_log = log is None
    log = log or (lambda line: print(line, flush=True))
    params = cfgs[0].ga_params()
    generations = cfgs[0].generations
    runs = []
    for cfg, out, checkpoint in zip(cfgs, outs, checkpoints):
        loaded = load_checkpoint(cfg, checkpoint)
        if loaded:
            log(f"resuming seed {cfg.seed} from {checkpoint} at generation {loaded[0].generation}")
        else:
            loaded = ga.init(params, cfg.seed), History(), None, None
        runs.append(_Run(cfg, out, checkpoint, *loaded))
    provenance = {"workflow": workflow_config or {}}

    bar = None
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        from tqdm import tqdm

        desc = f"seed {cfgs[0].seed}" if len(cfgs) == 1 else f"{len(cfgs)} runs"
        bar = tqdm(total=generations * len(runs), initial=sum(r.state.generation for r in runs), desc=desc, unit="gen")
        if default_log:  # print the log lines above the bar, not through it
            log = lambda line: tqdm.write(line, file=sys.stdout)  # noqa: E731
    prefix = (lambda run: "") if len(runs) == 1 else (lambda run: f"seed {run.cfg.seed} ")
    started, done_here = time.perf_counter(), 0
    while True:
        active = [r for r in runs if r.state.generation < generations]
        if not active:
            break
        t0 = time.perf_counter()
        populations = [ga.ask(params, r.state) for r in active]
        results = generation_fitness(active, populations)
        done_here += 1
        step = time.perf_counter() - t0
        per_gen = (time.perf_counter() - started) / done_here
        eta = per_gen * (generations - min(r.state.generation for r in active) - 1)
        for run, pop, (fit, trial_steps) in zip(active, populations, results):
            run.evaluated, run.fitness = pop, fit
            run.history.add(pop, fit, trial_steps)
            gen = run.state.generation
            run.state = ga.tell(params, run.state, fit)
            log(
                f"{prefix(run)}generation {gen + 1}/{generations} best {run.history.best[-1]:.3f} "
                f"mean {run.history.mean[-1]:.3f} s/gen {step:.3f} ETA {_hms(eta)}"
            )
            if bar is not None:
                bar.update(1)
            if run.state.generation % run.cfg.evolution.checkpoint_every == 0 or run.state.generation == generations:
                io.write_dataset(_checkpoint_dataset(run.cfg, run.state, run.history, run.evaluated, run.fitness),
                                 run.checkpoint, config={"evolution": run.cfg.as_dict(), **provenance},
                                 seed=run.cfg.seed, before_commit=_checkpoint_pause, contract=contracts.CHECKPOINT)
    if bar is not None:
        bar.close()
    for run in runs:
        ds = run_dataset(run.cfg, run.history, run.evaluated, run.fitness)
        io.write_dataset(ds, run.out, config={"evolution": run.cfg.as_dict(), **provenance}, seed=run.cfg.seed,
                         contract=contracts.RUN)
        log(f"wrote {run.out}")
    return [r.out for r in runs]


@dataclass
class _Run:
    """One run of a batch: its settings, files, GA state, history and last evaluated generation."""

    cfg: RunConfig
    out: Path
    checkpoint: Path
    state: ga.GAState
    history: History
    evaluated: np.ndarray | None
    fitness: np.ndarray | None


def _evolved_robots(run: xr.Dataset) -> int:
    """The robot count a run dataset was evolved for (its record names one only when it is not 2; an empty
    record: 2)."""
    try:
        return int(json.loads(str(run.attrs.get("evolution_config", "")) or "{}").get("n_robots", 2))
    except (ValueError, AttributeError) as exc:
        raise io.DatasetError(f"run of seed {run.attrs.get('seed')}: unreadable evolution_config: {exc}") from exc


def combine(run_paths, out, workflow_config=None) -> Path:
    """Stack per-run datasets into one dataset with a ``run`` dimension (coordinate = seed)."""
    runs = [contracts.load_run(p) for p in run_paths]
    seeds = [int(r.attrs["seed"]) for r in runs]
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise io.DatasetError(f"runs share a seed: {', '.join(map(str, repeated))} (each run must be a different seed)")
    lengths = {r.sizes["generation"] for r in runs}
    if len(lengths) != 1:
        raise io.DatasetError(f"runs differ in length: {sorted(lengths)} generations")
    robots = sorted({_evolved_robots(r) for r in runs})
    if len(robots) != 1:
        raise io.DatasetError(f"runs were evolved for different numbers of robots: {robots}")
    keep = ["best_fitness", "mean_fitness", "min_fitness", "best_genotype", "trial_steps"]
    ds = xr.concat([r[keep] for r in runs], dim=xr.DataArray(seeds, dims="run", name="run"))
    best = ds.best_fitness
    reached = best >= F_MAX - F_MAX_TOL
    ds["reached_F100"] = reached.any("generation").assign_attrs(long_name="some generation's best reached F = 100")
    first = reached.argmax("generation").where(reached.any("generation"), -1).astype(np.int32)
    ds["first_generation_F100"] = first.assign_attrs(long_name="first generation whose best reached F = 100 (-1: never)")
    ds["max_fitness"] = best.max("generation").assign_attrs(units="1", long_name="highest best fitness of the run")
    ds["run"].attrs["long_name"] = "evolutionary run (its seed)"
    ds.attrs = {}
    extra = {"runs": json.dumps(seeds), **({"n_robots": robots[0]} if robots[0] != 2 else {})}  # two robots: as before
    return io.write_dataset(ds, out, config=workflow_config or {}, extra_attrs=extra, contract=contracts.EVOLUTION)


# ---------------------------------------------------------------- CLI

# What `sbotlab evolve` reads and may override: the evolution settings of one run.
RUN_SETTINGS = sections.uses(EvolutionConfig, *EvolutionConfig.run_keys())


def evolve_arguments(p):
    p.add_argument("--seed", type=int, nargs="+", required=True,
                   help="the run's seed; several seeds evolve their runs together, in one batch (evolution.batch_runs)")
    p.add_argument("--out", nargs="+", required=True, help="output netCDF file, one per seed")
    p.add_argument("--checkpoint", nargs="+", default=None, help="checkpoint file, one per seed (default: OUT.checkpoint.nc)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (log lines only)")
    p.add_argument("--n-robots", type=int, default=2,
                   help="robots per trial: 2 (section 5), or more in the N-robot world with the N-robot fitness")
    sections.add_options(p, RUN_SETTINGS)
    return _run_cli


def combine_arguments(c):
    c.add_argument("runs", nargs="+")
    c.add_argument("--out", required=True)
    c.add_argument("--workflow-config", default=None)
    return _combine_cli


def _run_cli(args):
    n = len(args.seed)
    if len(args.out) != n or (args.checkpoint is not None and len(args.checkpoint) != n):
        raise UsageError(f"{n} seed(s) need as many --out files{' and --checkpoint files' if args.checkpoint else ''}, "
                         f"got {len(args.out)}{f' and {len(args.checkpoint)}' if args.checkpoint else ''}")
    outs = [writable_output(o) for o in args.out]
    checkpoints = [writable_output(c) for c in args.checkpoint] if args.checkpoint else [None] * n
    (evolution,), config = sections.from_args(args, RUN_SETTINGS)  # the workflow schema's ranges, e.g. theta_n <= 360
    try:
        cfgs = run_configs(evolution, args.seed, args.n_robots)
        _check_batch(cfgs, outs, checkpoints)  # shared seeds or files, an output that is its own checkpoint
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    # A checkpoint of another configuration, or an inconsistent one, is a CheckpointError (a DatasetError).
    evolve_runs(cfgs, outs, checkpoints, workflow_config=config, progress=False if args.no_progress else None)
    return 0


def _combine_cli(args):
    out = writable_output(args.out)
    combine(args.runs, out, load_workflow_config(args.workflow_config))  # runs that do not fit: DatasetError
    return 0
