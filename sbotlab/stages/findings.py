"""The paper's findings read per evolutionary outcome, and what sets the role (chapter "What sets the role").

One chosen controller is one draw of evolution.  ``sbotlab run-findings``
takes, for every run, its best genotype at every ``stride``-th generation and
at the last one, and measures on each the findings of section 6.2:

* success and gripper per Theta_n duplet, as in the post-evaluation (its
  theta_n and trial rule; this section's ``trials_per_duplet`` and ``seed``);
* a short noise sweep (Fig. 5's three conditions at ``noise_levels``,
  ``noise_trials`` each);
* the share of successful recorded trials that go through a role-allocation
  phase (``ra_trials`` recorded trials, half asymmetric, half symmetric; the
  phase detector of ``behaviour``).

``sbotlab role-map`` takes the chosen controller and every run's best genotype
of its last generation and runs them with every noise term off on the role
map's grid (``role_map``: duplets x start distances x orientation offsets),
and at ``noise_starts`` fixed starts per duplet with and without noise during
the trial.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from sbotlab.analysis import role_map as rmap
from sbotlab.analysis import roles
from sbotlab.analysis.behaviour import detected_phases
from sbotlab.analysis.records import per_controller, run_attrs
from sbotlab.analysis.statistics import bootstrap_mean_ci
from sbotlab.analysis.trials import CONDITIONS, condition_trials, theta_trials, trace_trials
from sbotlab.data import contracts
from sbotlab.data.io import write_dataset
from sbotlab.settings.arguments import UsageError, writable_output


def controller_generations(n_generations: int, stride: int) -> np.ndarray:
    """Generations read per run: every ``stride``-th (stride - 1, 2 stride - 1, ...) and the last one."""
    n, s = int(n_generations), int(stride)
    if n < 1 or s < 1:
        raise ValueError(f"need at least one generation and a stride >= 1, got {n} and {s}")
    return np.unique(np.append(np.arange(s - 1, n, s), n - 1))


def _ra_phase_counts(genotype, n_trials: int, seed: int, max_collisions: int) -> tuple[int, int]:
    """(successful recorded trials, those with a role-allocation phase) of one controller."""
    from sbotlab.engine import evaluate

    trials, _ = trace_trials(n_trials, seed)
    rec = evaluate.record(genotype, trials, world_overrides={"max_collisions": int(max_collisions)})
    gripper, end = rec["gripper"].values, rec["end_step"].values
    dt = float(rec["time"].values[1] - rec["time"].values[0])
    ok = np.flatnonzero(gripper >= 0)
    with_ra = sum(not detected_phases(rec["pos"].values[i], rec["heading"].values[i], end[i], gripper[i], dt).ra_skipped
                  for i in ok)
    return int(len(ok)), int(with_ra)


def run_findings(evolution: xr.Dataset, stride: int, trials_per_duplet: int, noise_levels, noise_trials: int,
                 ra_trials: int, seed: int, theta_n: int, max_collisions: int) -> xr.Dataset:
    """The ``run_findings.nc`` dataset (run, generation, ...): see the module docstring."""
    from sbotlab.engine import evaluate

    gens = controller_generations(evolution.sizes["generation"], stride)
    runs = evolution["run"].values
    best = evolution["best_genotype"].isel(generation=gens).transpose("run", "generation", "gene").values
    n_run, n_gen = len(runs), len(gens)
    genotypes = best.reshape(n_run * n_gen, -1).astype(np.float64)
    if not np.all(np.isfinite(genotypes)):
        raise ValueError("evolution dataset holds a non-finite best genotype")
    world = {"max_collisions": int(max_collisions)}

    trials, duplets = theta_trials(theta_n, trials_per_duplet, seed)
    raw = evaluate.run_trials(genotypes, trials, world_overrides=world)
    m = len(duplets)
    order = np.lexsort((trials.repeat, trials.duplet))  # (duplet, repeat)
    grip = raw["gripper"][:, order].reshape(n_run, n_gen, m, trials_per_duplet)
    n_success = (grip >= 0).sum(axis=-1)
    n_l = (grip == roles.GRIPPER_L).sum(axis=-1)

    levels = np.asarray(noise_levels, np.float64)
    shape = (n_run, n_gen, len(CONDITIONS), len(levels))
    mean_f, lo_f, hi_f, rate = (np.empty(shape) for _ in range(4))
    for c, cond in enumerate(CONDITIONS):
        ctr = condition_trials(cond, noise_trials, seed)
        for k, level in enumerate(levels):
            res = evaluate.evaluate(genotypes, ctr, noise_scale=float(level), world_overrides=world)
            f = res["F"].values
            lo, hi = bootstrap_mean_ci(f, seed=seed)
            mean_f[:, :, c, k] = f.mean(axis=1).reshape(n_run, n_gen)
            lo_f[:, :, c, k], hi_f[:, :, c, k] = lo.reshape(n_run, n_gen), hi.reshape(n_run, n_gen)
            rate[:, :, c, k] = res["gripped"].values.mean(axis=1).reshape(n_run, n_gen)

    ra = np.array([_ra_phase_counts(g, ra_trials, seed, max_collisions) for g in genotypes]).reshape(n_run, n_gen, 2)

    rg, dd = ("run", "generation"), ("run", "generation", "duplet")
    sweep = ("run", "generation", "condition", "noise_scale")
    sym = np.isclose(duplets[:, 0], duplets[:, 1])
    return xr.Dataset(
        {
            "evolution_best_fitness": (rg, evolution["best_fitness"].isel(generation=gens).transpose("run", "generation")
                                       .values.astype(np.float64), {"long_name": "the genotype's F in its generation"}),
            "genotype": (("run", "generation", "gene"), best.astype(np.float32),
                         {"long_name": "the run's best genotype of the generation"}),
            "n_success": (dd, n_success.astype(np.int32), {"long_name": "successful post-evaluation trials"}),
            "n_l_gripper": (dd, n_l.astype(np.int32), {"long_name": "successful trials in which s-bot L gripped"}),
            "mean_fitness": (sweep, mean_f, {"long_name": "mean F of the short noise sweep"}),
            "fitness_ci_low": (sweep, lo_f, {"long_name": "95 % percentile bootstrap CI of the mean, low"}),
            "fitness_ci_high": (sweep, hi_f, {"long_name": "95 % percentile bootstrap CI of the mean, high"}),
            "success_rate": (sweep, rate, {"long_name": "share of the sweep's trials with a grip"}),
            "ra_n_success": (rg, ra[..., 0].astype(np.int32), {"long_name": "successful recorded trials"}),
            "ra_n_with_phase": (rg, ra[..., 1].astype(np.int32),
                                {"long_name": "successful recorded trials with a role-allocation phase"}),
        },
        coords={
            "run": ("run", runs.astype(np.int64)),
            "generation": ("generation", gens.astype(np.int64)),
            "gene": ("gene", np.arange(best.shape[-1])),
            "duplet": ("duplet", np.arange(m)),
            "alpha": ("duplet", np.degrees(duplets[:, 0]), {"units": "degree"}),
            "beta": ("duplet", np.degrees(duplets[:, 1]), {"units": "degree"}),
            "symmetric": ("duplet", sym),
            "condition": ("condition", np.array(CONDITIONS, dtype=object)),
            "noise_scale": ("noise_scale", levels),
        },
        attrs={**run_attrs(theta_n, trials_per_duplet, seed, 1.0, max_collisions),
               "stride": int(stride), "noise_trials": int(noise_trials), "ra_trials": int(ra_trials)},
    )


# ---------------------------------------------------------------- role map


def role_map_dataset(genotypes, labels, runs, generations, theta_n: int, distance_steps: int, offset_steps: int,
                     noise_starts: int, noise_repeats: int, seed: int, max_collisions: int) -> xr.Dataset:
    """The ``role_map.nc`` dataset (controller, duplet, ...): see the module docstring and ``role_map``."""
    from sbotlab.engine import orientations

    duplets = orientations.duplets(theta_n)
    distances, offsets = rmap.grid_axes(distance_steps, offset_steps)
    g = np.asarray(genotypes, np.float64)
    grid = rmap.role_map(g, duplets, distances, offsets, seed, max_collisions)
    det, noisy = rmap.noise_test(g, duplets, noise_starts, noise_repeats, seed, max_collisions)
    measures = [rmap.grid_measures(x) for x in grid]
    cd = ("controller", "duplet")
    data = {name: (cd, np.stack([mm[name] for mm in measures])) for name in measures[0]}
    data["offset_follow_share"] = (cd, np.stack([rmap.offset_follow_share(x, offsets, offsets) for x in grid]))
    data["noise_share"] = (cd, rmap.noise_share(det, noisy))
    data["noise_role_ratio"] = (cd, rmap.majority_share(noisy, axis=(2, 3)))
    data["gripper"] = (("controller", "duplet", "distance", "offset_l", "offset_r"), grid,
                       {"long_name": "gripping robot with every noise term off: 0 L, 1 R, -1 none"})
    data["fixed_start_gripper"] = (("controller", "duplet", "start"), det,
                                   {"long_name": "gripper at the fixed start, noise off"})
    data["noisy_gripper"] = (("controller", "duplet", "start", "repeat"), noisy,
                             {"long_name": "gripper at the fixed start, noise on during the trial"})
    return xr.Dataset(
        data,
        coords={
            "controller": ("controller", np.array(labels, dtype=object)),
            "run": ("controller", np.asarray(runs, np.int64)),
            "generation": ("controller", np.asarray(generations, np.int64)),
            "duplet": ("duplet", np.arange(len(duplets))),
            "alpha": ("duplet", np.degrees(duplets[:, 0]), {"units": "degree"}),
            "beta": ("duplet", np.degrees(duplets[:, 1]), {"units": "degree"}),
            "symmetric": ("duplet", orientations.is_symmetric(duplets)),
            "distance": ("distance", distances, {"units": "cm", "long_name": "start distance"}),
            "offset_l": ("offset_l", offsets, {"units": "degree", "long_name": "s-bot L's orientation offset"}),
            "offset_r": ("offset_r", offsets, {"units": "degree", "long_name": "s-bot R's orientation offset"}),
            "start": ("start", np.arange(int(noise_starts))),
            "repeat": ("repeat", np.arange(int(noise_repeats))),
        },
        attrs={"theta_n": int(theta_n), "seed": int(seed), "max_collisions": int(max_collisions),
               "offset_limit_deg": rmap.OFFSET_LIMIT_DEG},
    )


def role_map_controllers(selection: xr.Dataset, evolution: xr.Dataset | None):
    """(genotypes, labels, runs, generations): the chosen controller, then each run's best of its last generation.

    Without ``evolution`` (a build of the reference controller, which evolves nothing), the chosen one alone.
    """
    genotypes = [contracts.chosen_genotype(selection)]
    labels = ["chosen"]
    runs, gens = [int(selection["chosen_run"].item())], [int(selection["chosen_generation"].item())]
    if evolution is None:
        return np.stack(genotypes), labels, runs, gens
    last = int(evolution.sizes["generation"]) - 1
    for r in evolution["run"].values:
        genotypes.append(evolution["best_genotype"].sel(run=int(r)).isel(generation=last).values.astype(np.float64))
        labels.append(f"run {int(r)}")
        runs.append(int(r))
        gens.append(last)
    return np.stack(genotypes), labels, runs, gens


# ---------------------------------------------------------------- command line


def run_findings_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--evolution", required=True, help="evolution.nc")
    p.add_argument("--out", required=True)
    sections.add_options(p, sections.RunFindingsConfig, sections.uses(sections.PostevalConfig, "theta_n", "max_collisions"))
    return _run_findings


def role_map_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True, help="selection.nc (the chosen controller)")
    p.add_argument("--evolution", default=None,
                   help="evolution.nc (each run's last best genotype); without it, the chosen controller alone")
    p.add_argument("--out", required=True)
    sections.add_options(p, sections.RoleMapConfig, sections.uses(sections.PostevalConfig, "theta_n", "max_collisions"))
    return _run_role_map


def _run_findings(args):
    from sbotlab.settings import sections

    (rf, post), config = sections.from_args(args, sections.RunFindingsConfig,
                                          sections.uses(sections.PostevalConfig, "theta_n", "max_collisions"))
    out = writable_output(args.out)
    evo = contracts.load_evolution(args.evolution)
    try:
        ds = run_findings(evo, rf.stride, rf.trials_per_duplet, rf.noise_levels, rf.noise_trials, rf.ra_trials,
                          rf.seed, post.theta_n, post.max_collisions)
    except ValueError as exc:
        raise UsageError(f"{args.evolution}: {exc}") from exc
    write_dataset(ds, out, config=config, seed=rf.seed, contract=contracts.RUN_FINDINGS)
    pc = per_controller(ds)
    last = pc.isel(generation=-1)
    pct = lambda x: f"{x:.0%}" if np.isfinite(x) else "n/a"  # noqa: E731
    print(f"run findings: {ds.sizes['run']} runs x {ds.sizes['generation']} generations; last generation: "
          + "; ".join(f"run {int(r)} success {pct(a)} / {pct(s)} (asymmetric / symmetric), asymmetric role ratio "
                      f"{pct(q)}" for r, a, s, q in zip(last.run.values, last.success_asym.values,
                                                         last.success_sym.values, last.role_ratio_asym.values)))
    return 0


def _run_role_map(args):
    from sbotlab.settings import sections

    (rm, post), config = sections.from_args(args, sections.RoleMapConfig,
                                          sections.uses(sections.PostevalConfig, "theta_n", "max_collisions"))
    out = writable_output(args.out)
    sel = contracts.load_selection(args.selection)
    evo = contracts.load_evolution(args.evolution) if args.evolution else None
    genotypes, labels, runs, gens = role_map_controllers(sel, evo)
    ds = role_map_dataset(genotypes, labels, runs, gens, post.theta_n, rm.distance_steps, rm.offset_steps,
                          rm.noise_starts, rm.noise_repeats, rm.seed, post.max_collisions)
    write_dataset(ds, out, config=config, seed=rm.seed, contract=contracts.ROLE_MAP)
    asym = ~ds["symmetric"].values

    def median(v):
        v = v[asym & np.isfinite(v)]
        return f"{np.median(v):.0%}" if len(v) else "n/a"

    print("role map, medians over asymmetric duplets: " + "; ".join(
        f"{lab}: zero-noise role ratio {median(z)}, distance share {median(d)}, noise share {median(n)}"
        for lab, z, d, n in zip(labels, ds.zero_noise_role_ratio.values, ds.distance_share.values,
                                ds.noise_share.values)))
    return 0

