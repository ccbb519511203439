"""The sensitivity study's measurements (book/sensitivity.md).

``sbotlab pool-roles``: the ``top`` pool members of a selection (highest mean
F first), each post-evaluated on the post-evaluation's own trials (same seed,
so the chosen member reproduces ``posteval.nc``), with their success and role
ratios, and whether each member's mean F is statistically tied with the
chosen one's: a paired comparison on the same trials, tied when the 95 %
normal-approximation interval of the mean difference holds 0.

``sbotlab variants-summary``: one row per variant (the baseline first) of the
quantities the chapter reports, from each variant's datasets (its figure:
``sbotlab figure sbotlab-variants-noise``).

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from sbotlab.analysis.behaviour import PhaseRule, detect_trial, sign_change_events, trace_signals
from sbotlab.analysis.records import DOES_BOTH, does_both, per_controller, posteval_dataset
from sbotlab.analysis.statistics import binomial_ci, median_ci, paired_tie
from sbotlab.data import contracts
from sbotlab.data.io import DatasetError, write_dataset
from sbotlab.settings.arguments import UsageError, writable_output
from sbotlab.settings.variants import BASELINE

TIE_LEVEL = 0.95
RATIO_OF_ASYMMETRIC = 0.95  # the noise factor at which symmetric success reaches 95 % of asymmetric


def symmetric_reach(levels, asymmetric, symmetric, ratio: float = RATIO_OF_ASYMMETRIC) -> float:
    """The smallest noise factor from which symmetric success stays >= ratio x asymmetric (NaN: never).

    A level with no asymmetric success does not count as reached (0 >= 0 says nothing).
    """
    levels, a, s = (np.asarray(x, np.float64) for x in (levels, asymmetric, symmetric))
    ok = (s >= ratio * a) & (a > 0)
    for i in range(len(levels)):
        if ok[i:].all():
            return float(levels[i])
    return float("nan")


# ---------------------------------------------------------------- pool roles


def pool_roles(selection: xr.Dataset, evolution: xr.Dataset, top: int, theta_n: int, trials_per_duplet: int,
               seed: int, max_collisions: int) -> xr.Dataset:
    """Post-evaluate the ``top`` pool members; see the module docstring."""
    order = np.argsort(-selection["mean_fitness"].values, kind="stable")[: int(top)]
    chosen = int(selection["chosen_member"].values)
    if chosen in order:
        order = np.concatenate([[chosen], order[order != chosen]])
    else:
        order = np.concatenate([[chosen], order[:-1]])
    runs = selection["run"].values[order]
    gens = selection["generation"].values[order]
    results = []
    for r, g in zip(runs, gens):
        genotype = evolution["best_genotype"].sel(run=int(r)).isel(generation=int(g)).values
        results.append(posteval_dataset(genotype, theta_n, trials_per_duplet, seed, max_collisions=max_collisions))
    sym = results[0]["symmetric"].values.astype(bool)
    f_chosen = results[0]["fitness"].values
    out = {k: [] for k in ("success_asym", "success_sym", "role_ratio_asym", "role_ratio_sym", "posteval_mean_F",
                           "diff_F", "diff_half_width", "tied")}
    for ds in results:
        ok, rr = ds["success"].values, ds["role_ratio"].values
        out["success_asym"].append(ok[~sym].mean())
        out["success_sym"].append(ok[sym].mean())
        out["role_ratio_asym"].append(np.nanmedian(rr[~sym]) if np.isfinite(rr[~sym]).any() else np.nan)
        out["role_ratio_sym"].append(np.nanmedian(rr[sym]) if np.isfinite(rr[sym]).any() else np.nan)
        out["posteval_mean_F"].append(ds["fitness"].values.mean())
        mean, half, tied = paired_tie(ds["fitness"].values, f_chosen)
        out["diff_F"].append(mean)
        out["diff_half_width"].append(half)
        out["tied"].append(tied)
    dims = ("rank",)
    return xr.Dataset(
        {
            "run": (dims, runs.astype(np.int32)),
            "generation": (dims, gens.astype(np.int32)),
            "selection_mean_F": (dims, selection["mean_fitness"].values[order], {"long_name": "mean F in the selection"}),
            "posteval_mean_F": (dims, np.array(out["posteval_mean_F"]), {"long_name": "mean F on the post-evaluation trials"}),
            "success_asym": (dims, np.array(out["success_asym"])),
            "success_sym": (dims, np.array(out["success_sym"])),
            "role_ratio_asym": (dims, np.array(out["role_ratio_asym"]), {"long_name": "median role ratio, asymmetric duplets"}),
            "role_ratio_sym": (dims, np.array(out["role_ratio_sym"]), {"long_name": "median role ratio, symmetric duplets"}),
            "diff_F": (dims, np.array(out["diff_F"]), {"long_name": "mean F minus the chosen member's, same trials"}),
            "diff_half_width": (dims, np.array(out["diff_half_width"]), {"long_name": "95 % half-width of diff_F"}),
            "tied": (dims, np.array(out["tied"]), {"long_name": "mean F statistically tied with the chosen member's"}),
        },
        coords={"rank": ("rank", np.arange(len(order)), {"long_name": "0: the chosen member, then by selection mean F"})},
        attrs={"theta_n": int(theta_n), "trials_per_duplet": int(trials_per_duplet), "seed": int(seed),
               "max_collisions": int(max_collisions), "tie_rule": "paired 95 % normal interval of the mean F difference holds 0"},
    )


# ---------------------------------------------------------------- summary


def summarise_variant(folder) -> dict:
    """The chapter's quantities for one variant's folder of datasets."""
    folder = Path(folder)
    evo = contracts.load_evolution(folder / "evolution.nc")
    pe = contracts.load_posteval(folder / "posteval.nc")
    sweep = contracts.load_noise_sweep(folder / "noise_sweep.nc")
    br = contracts.load_noise_breakdown(folder / "noise_breakdown.nc")
    ph = contracts.load_phases(folder / "phases.nc")
    pr = contracts.load_pool_roles(folder / "pool_roles.nc")
    last = per_controller(contracts.load_run_findings(folder / "run_findings.nc")).isel(generation=-1)
    reached = evo["reached_F100"].values.astype(bool)
    first = evo["first_generation_F100"].values
    sym = pe["symmetric"].values.astype(bool)
    ok = pe["success"].values
    row = {
        "runs": int(evo.sizes["run"]),
        "generations": int(evo.sizes["generation"]),
        "runs_F100": int(reached.sum()),
        "first_F100": int(first[reached].min()) if reached.any() else -1,
        "best_F": float(evo["max_fitness"].values.max()),
    }
    for name, mask in (("asym", ~sym), ("sym", sym)):
        k, n = int(ok[mask].sum()), int(ok[mask].size)
        lo, hi = binomial_ci(k, n)
        row.update({f"success_{name}": k / n, f"success_{name}_low": lo, f"success_{name}_high": hi})
        m, lo, hi = median_ci(pe["role_ratio"].values[mask])
        row.update({f"role_ratio_{name}": m, f"role_ratio_{name}_low": lo, f"role_ratio_{name}_high": hi})
    cond = list(sweep["condition"].values)
    sr = sweep["success_rate"].values
    row["sym_reach"] = symmetric_reach(sweep["noise_scale"].values, sr[cond.index("asymmetric")], sr[cond.index("symmetric")])
    succ = ph["success"].values.astype(bool)
    row["ra_share"] = float((~ph["ra_skipped"].values.astype(bool))[succ].mean()) if succ.any() else float("nan")
    row["ra_n"] = int(succ.sum())
    rr = pr["role_ratio_asym"].values
    tied = pr["tied"].values.astype(bool)
    finite, finite_tied = rr[np.isfinite(rr)], rr[tied & np.isfinite(rr)]
    stat = lambda f, v: float(f(v)) if len(v) else float("nan")  # noqa: E731
    row.update({
        "pool_n": int(len(rr)),
        "pool_rr_asym_min": stat(np.min, finite), "pool_rr_asym_median": stat(np.median, finite),
        "pool_rr_asym_max": stat(np.max, finite),
        "tied_n": int(tied.sum()),
        "tied_rr_asym_min": stat(np.min, finite_tied), "tied_rr_asym_max": stat(np.max, finite_tied),
    })
    run_values = {q: last[q].values for q in ("success_asym", "success_sym", "role_ratio_asym", "role_ratio_sym")}
    row.update({
        "runs_read": int(last.sizes["run"]),
        "runs_both": int(does_both(run_values["success_sym"], run_values["role_ratio_asym"]).sum()),
        "runs_rr_asym_high": int((run_values["role_ratio_asym"] >= DOES_BOTH).sum()),
        "runs_sym_success_high": int((run_values["success_sym"] >= DOES_BOTH).sum()),
    })
    curves = {
        "runs": run_values,
        "sweep_levels": sweep["noise_scale"].values,
        "sym_success": sr[cond.index("symmetric")],
        "asym_success": sr[cond.index("asymmetric")],
        "breakdown_components": list(br["component"].values),
        "breakdown": br["success_rate"].values,
        "pool_rr_asym": rr,
        "pool_tied": tied,
    }
    return row, curves


def summary_dataset(data_dir, names, descriptions=None) -> xr.Dataset:
    """The ``variants_summary.nc`` dataset: rows for ``names`` ('baseline' = data_dir itself)."""
    rows, curves = [], []
    for name in names:
        folder = Path(data_dir) if name == "baseline" else Path(data_dir) / "variants" / name
        r, c = summarise_variant(folder)
        rows.append(r)
        curves.append(c)
    levels = curves[0]["sweep_levels"]
    for name, c in zip(names, curves):
        if not np.array_equal(c["sweep_levels"], levels):
            raise DatasetError(f"variant {name!r}: noise levels {c['sweep_levels'].tolist()} differ from the baseline's")
    comps = curves[0]["breakdown_components"]
    top = max(len(c["pool_rr_asym"]) for c in curves)
    pad = lambda a, fill: np.concatenate([np.asarray(a, float), np.full(top - len(a), fill)])  # noqa: E731
    n_runs = max(r["runs_read"] for r in rows)
    pad_runs = lambda a: np.concatenate([np.asarray(a, float), np.full(n_runs - len(a), np.nan)])  # noqa: E731
    data = {key: ("variant", np.array([r[key] for r in rows])) for key in rows[0]}
    for q in curves[0]["runs"]:
        data[f"run_{q}"] = (("variant", "run_index"), np.stack([pad_runs(c["runs"][q]) for c in curves]),
                            {"long_name": f"{q} of each run's best controller of its last generation read"})
    data.update({
        "sym_success": (("variant", "noise_scale"), np.stack([c["sym_success"] for c in curves])),
        "asym_success": (("variant", "noise_scale"), np.stack([c["asym_success"] for c in curves])),
        "breakdown_success": (("variant", "component", "noise_scale"), np.stack([c["breakdown"] for c in curves]),
                              {"long_name": "symmetric success with only this noise source scaled"}),
        "pool_rr_asym": (("variant", "rank"), np.stack([pad(c["pool_rr_asym"], np.nan) for c in curves]),
                         {"long_name": "median asymmetric role ratio of the top pool members (rank 0: chosen)"}),
        "pool_tied": (("variant", "rank"), np.stack([pad(c["pool_tied"], 0) for c in curves]).astype(bool)),
    })
    descriptions = descriptions or {}
    return xr.Dataset(
        data,
        coords={
            "variant": ("variant", list(names)),
            "description": ("variant", [descriptions.get(n, "") for n in names]),
            "noise_scale": ("noise_scale", levels),
            "component": ("component", comps),
            "rank": ("rank", np.arange(top)),
            "run_index": ("run_index", np.arange(n_runs)),
        },
        attrs={"ratio_of_asymmetric": RATIO_OF_ASYMMETRIC, "does_both": DOES_BOTH},
    )


# ---------------------------------------------------------------- command line


def pool_roles_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True)
    p.add_argument("--evolution", required=True)
    p.add_argument("--out", required=True)
    sections.add_options(p, sections.PoolRolesConfig, sections.PostevalConfig)  # the post-evaluation's trials
    return _run_pool_roles


def summary_arguments(s):
    from sbotlab.settings import sections

    s.add_argument("--data", required=True, help="data/<scale>")
    s.add_argument("--names", nargs="+", default=None,
                   help="'baseline' and the variant names (default: 'baseline' and the config's variants)")
    s.add_argument("--out", required=True)
    sections.add_options(s)
    return _run_summary


def _run_pool_roles(args):
    from sbotlab.settings import sections

    (roles, post), config = sections.from_args(args, sections.PoolRolesConfig, sections.PostevalConfig)
    out = writable_output(args.out)
    sel = contracts.load_selection(args.selection)
    evo = contracts.load_evolution(args.evolution)
    ds = pool_roles(sel, evo, roles.top, post.theta_n, post.trials_per_duplet, post.seed, post.max_collisions)
    write_dataset(ds, out, config=config, seed=post.seed, contract=contracts.POOL_ROLES)
    print(f"{int(ds.tied.sum())} of {ds.sizes['rank']} top members tied with the chosen one; asymmetric role ratios "
          + ", ".join(f"{v:.0%}" for v in ds.role_ratio_asym.values))
    return 0


def _run_summary(args):
    from sbotlab.settings import sections

    _, config = sections.from_args(args)
    try:
        names = args.names or [BASELINE, *sections.VariantsConfig.from_config(config).names]
    except ValueError as exc:  # a bad variant name or key
        raise UsageError(str(exc)) from exc
    out = writable_output(args.out)
    descriptions = {"baseline": "this reconstruction's defaults"}
    for name in names:
        path = Path(args.data) / "variants" / name / "config.json"
        if name != "baseline" and path.exists():
            descriptions[name] = json.loads(path.read_text()).get("variant", {}).get("description", "")
    ds = summary_dataset(args.data, names, descriptions)
    write_dataset(ds, out, config=config, contract=contracts.VARIANTS_SUMMARY)
    print(f"wrote {out}")
    return 0


def ra_diagnostics(traces: xr.Dataset, amplitudes=(10.0, 5.0, 2.5)) -> dict:
    """Evidence on the RA phase from recorded trials (successful ones only).

    For each turning-rate ``amplitude`` (the detector's default first), the
    share of successful trials in which the phase detector finds an RA phase
    with that amplitude; then, before the gripping phase: its start time, the
    share of steps with the robots near each other, the largest |turning
    rate| of either robot, the sign changes of the turning rate per second
    (beyond 2.5 degree/s), and the share of near steps in which each robot
    keeps the other on its right (the paper's circling).
    """
    dt = float(traces["time"].values[1] - traces["time"].values[0])
    gripper = traces["gripper"].values.astype(int)
    end_step = traces["end_step"].values.astype(int)
    omega, bearing, distance = trace_signals(traces["heading"].values, traces["pos"].values, dt)  # trial, step, robot
    ok = np.flatnonzero(gripper >= 0)
    out = {"n_success": int(len(ok)), "n_trials": int(len(gripper)), "amplitudes": list(map(float, amplitudes))}
    if len(ok) == 0:
        return out
    base = PhaseRule()
    shares = []
    for a in amplitudes:
        rule = base._replace(amplitude=float(a))
        found = [not detect_trial(omega[n].T, bearing[n].T, distance[n], end_step[n], gripper[n], rule).ra_skipped for n in ok]
        shares.append(float(np.mean(found)))
    out["ra_share"] = shares
    t_gp, near, max_turn, changes, right = [], [], [], [], []
    for n in ok:
        ph = detect_trial(omega[n].T, bearing[n].T, distance[n], end_step[n], gripper[n], base)
        stop = max(ph.t_gp, 2)
        t_gp.append(ph.t_gp * dt)
        m = distance[n, 1:stop] < base.near_distance
        near.append(float(m.mean()))
        max_turn.append(float(np.abs(omega[n, 1:stop]).max()))
        ev = sign_change_events(omega[n, 1:stop].T, 2.5)
        changes.append(float(ev.sum(axis=-1).max() / (stop * dt)))
        if m.any():
            right.append(float(np.mean(bearing[n, 1:stop][m] < 0)))
    out.update({
        "t_gripping_median_s": float(np.median(t_gp)),
        "near_share_median": float(np.median(near)),
        "max_turn_median": float(np.median(max_turn)),
        "sign_changes_per_s_median": float(np.median(changes)),
        "right_side_share_median": float(np.median(right)) if right else float("nan"),
    })
    return out
