"""Post-evaluation of the chosen controller (section 6.2) and the recorded trials of Fig. 3.

``sbotlab posteval``: the chosen genotype of ``selection.nc`` on every Theta_8
duplet ``trials_per_duplet`` times (keyed by the post-evaluation seed,
distance from U[25, 30] cm, full noise).  The simulated post-evaluation is
binary and allows no recovery manoeuvre: a trial ends

* at a grip (success),
* at the first penalised collision, i.e. one that is not an accepted grasping
  manoeuvre (failure), or
* after 250 steps = 50 simulated seconds (failure, time limit).

So ``success`` is "a grip within the time limit, before any penalised
collision".  ``--max-collisions 20`` gives the section-5 rule instead (a
trial survives up to 19 penalised collisions).

``sbotlab snapshots``: per-step recordings of the chosen controller on
Theta_8 trials (snapshots seed, same trial rules), keeping one typical
successful and one typical failed trial, with the steps shown in Fig. 3:
the middle steps of the successful trial's detected phases (preferring a trial
that goes through a role-allocation phase), fixed fractions otherwise.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from sbotlab.analysis.behaviour import detected_phases
from sbotlab.analysis.records import POSTEVAL_MAX_COLLISIONS, posteval_dataset, run_attrs
from sbotlab.analysis.trials import theta_trials
from sbotlab.data import contracts, paper
from sbotlab.data.io import write_dataset
from sbotlab.settings.arguments import UsageError, check_positive, writable_output

# the five moments Fig. 3 shows (the behavioural phases are sbotlab.analysis.behaviour.PHASES)
SNAPSHOT_PHASES = ("initial", "starting", "role allocation", "gripping", "grip")
GRIP_LEAD_STEPS = 10  # the 'gripping' snapshot: 2 s (10 steps) before the trial's last step


# -------------------------------------------------------------- snapshots


def snapshot_steps(end_step: int, lead: int = GRIP_LEAD_STEPS) -> np.ndarray:
    """Steps shown in Fig. 3 for a trial that ran ``end_step`` steps (a simple fixed rule).

    initial = 0, starting = T/3, role allocation = T/2, gripping =
    max(T/2 + 1, T - lead) (2 s before the end), grip (or end) = T; all
    rounded and clipped to [0, T], non-decreasing.
    """
    T = int(end_step)
    if T < 0:
        raise ValueError(f"end_step must be >= 0, got {end_step}")
    third, half = int(round(T / 3)), int(round(T / 2))
    steps = np.array([0, third, half, max(half + 1, T - int(lead)), T])
    return np.maximum.accumulate(np.clip(steps, 0, T))


def phase_snapshot_steps(labels, end_step: int) -> np.ndarray | None:
    """Steps shown in Fig. 3 for a successful trial, from its detected phase labels.

    initial = 0, then the middle step of the starting, RA and gripping phases
    (labels 0, 1, 2), and grip = ``end_step``.  None when a phase is missing
    (e.g. the trial skipped the RA phase); the caller then falls back to
    ``snapshot_steps``.
    """
    labels = np.asarray(labels)
    steps = [0]
    for code in (0, 1, 2):
        idx = np.flatnonzero(labels == code)
        if not len(idx):
            return None
        steps.append(int(idx[len(idx) // 2]))
    steps.append(int(end_step))
    return np.maximum.accumulate(np.array(steps))


def typical_trial(end_steps, candidates, prefer=None) -> int | None:
    """Index of the candidate trial whose end step is closest to their median (ties: lowest index).

    If ``prefer`` (boolean mask) selects any candidate, only those are considered.
    """
    cand = np.flatnonzero(np.asarray(candidates, bool))
    if prefer is not None:
        pref = cand[np.asarray(prefer, bool)[cand]]
        if len(pref):
            cand = pref
    if not len(cand):
        return None
    e = np.asarray(end_steps, dtype=np.float64)[cand]
    return int(cand[np.argmin(np.abs(e - np.median(e)))])


def snapshot_dataset(genotype, seed: int, theta_n: int, trials_per_duplet: int,
                     noise_scale: float = 1.0, max_collisions: int = POSTEVAL_MAX_COLLISIONS) -> xr.Dataset:
    """Record the genotype on Theta_n x trials_per_duplet trials; keep one successful and one failed trial.

    The kept trials are the 'typical' ones (end step closest to the median of
    their kind), asymmetric duplets preferred.  A kind with no trial is left
    out and says so in ``success_found`` / ``failure_found``.
    """
    from sbotlab.engine import evaluate

    trials, _ = theta_trials(theta_n, trials_per_duplet, seed)
    rec = evaluate.record(genotype, trials, noise_scale=noise_scale,
                          world_overrides={"max_collisions": int(max_collisions)})
    ok = rec["gripper"].values >= 0
    asym = ~np.isclose(rec["alpha"].values, rec["beta"].values)
    end = rec["end_step"].values
    dt = float(rec["time"].values[1] - rec["time"].values[0])
    # Fig. 3 shows every phase: prefer successful trials whose detected phases include an RA phase.
    phase_steps = [
        phase_snapshot_steps(detected_phases(rec["pos"].values[i], rec["heading"].values[i], end[i],
                                             rec["gripper"].values[i], dt).labels, end[i]) if ok[i] else None
        for i in range(len(end))
    ]
    all_phases = np.array([st is not None for st in phase_steps])
    prefer_success = asym & all_phases if (asym & all_phases & ok).any() else (all_phases if (all_phases & ok).any()
                                                                              else asym)
    picks = {"success": typical_trial(end, ok, prefer_success), "failure": typical_trial(end, ~ok, asym)}
    kept = [(name, i) for name, i in picks.items() if i is not None]
    out = rec.isel(trial=[i for _, i in kept])
    out = out.assign_coords(
        trial=("trial", np.arange(len(kept))),
        example=("trial", np.array([name for name, _ in kept], dtype=object)),
        recorded_index=("trial", np.array([i for _, i in kept], dtype=np.int64)),
    )
    detected = np.array([phase_steps[i] is not None for _, i in kept], dtype=bool)
    out["phase_step"] = (
        ("trial", "phase"),
        np.stack([phase_steps[i] if phase_steps[i] is not None else snapshot_steps(int(end[i])) for _, i in kept])
        if kept else np.zeros((0, len(SNAPSHOT_PHASES)), int),
        {"long_name": "steps shown in Fig. 3",
         "comment": "phases_detected: middle steps of the detected starting, RA and gripping phases "
                    "(phase_snapshot_steps); otherwise fixed fractions of the trial (snapshot_steps)"},
    )
    out["phases_detected"] = ("trial", detected,
                              {"long_name": "phase_step comes from the detected phases of the trial"})
    out = out.assign_coords(phase=("phase", np.array(SNAPSHOT_PHASES, dtype=object)))
    out.attrs.update({
        "n_recorded": int(len(trials)),
        "n_recorded_success": int(ok.sum()),
        "success_found": int(picks["success"] is not None),
        "failure_found": int(picks["failure"] is not None),
        **run_attrs(theta_n, trials_per_duplet, seed, noise_scale, max_collisions),
        "choice_rule": "typical trial: end step closest to the median of its kind, asymmetric duplets preferred "
                       "(for the successful trial: those whose detected phases include an RA phase, if any)",
    })
    return out


# -------------------------------------------------------------------- CLI


def _add_common(p):
    p.add_argument("--selection", required=True, help="selection.nc with the chosen genotype")
    p.add_argument("--out", required=True, help="dataset to write")
    p.add_argument("--noise-scale", type=float, default=1.0)


def posteval_arguments(p):
    from sbotlab.settings import sections

    _add_common(p)
    sections.add_options(p, sections.PostevalConfig)
    return run_posteval


def snapshots_arguments(s):
    from sbotlab.settings import sections

    _add_common(s)
    s.add_argument("--theta-n", type=int, default=paper.POSTEVAL_THETA_N, help="trials start from the duplets of Theta_n")
    sections.add_options(s, sections.SnapshotsConfig, sections.uses(sections.PostevalConfig, "max_collisions"))
    return run_snapshots


def _selection_attrs(sel: xr.Dataset) -> dict:
    return {
        "chosen_run": int(sel["chosen_run"].item()),
        "chosen_generation": int(sel["chosen_generation"].item()),
        "fallback_used": int(bool(sel["fallback_used"].item())),
    }


def _run(args, config: dict, seed: int, build, contract) -> xr.Dataset:
    """Open the selection, build the dataset and write it under its ``contract`` (``config`` embedded)."""
    if not np.isfinite(args.noise_scale) or args.noise_scale < 0:
        raise UsageError(f"--noise-scale must be a finite number >= 0, got {args.noise_scale}")
    out = writable_output(args.out)
    sel = contracts.load_selection(args.selection)
    ds = build(contracts.chosen_genotype(sel, f"dataset {args.selection}"))
    ds.attrs.update(_selection_attrs(sel))
    write_dataset(ds, out, config=config, seed=seed, contract=contract)
    return ds


def run_posteval(args) -> int:
    from sbotlab.settings import sections

    (post,), config = sections.from_args(args, sections.PostevalConfig)
    ds = _run(args, config, post.seed, lambda g: posteval_dataset(g, post.theta_n, post.trials_per_duplet, post.seed,
                                                                  args.noise_scale, post.max_collisions),
              contracts.POSTEVAL)
    sym = ds["symmetric"].values
    print(
        f"posteval: {ds.sizes['duplet']} duplets x {ds.sizes['trial']} trials; success rate "
        f"{float(ds.success.mean()):.3f} (median per duplet: asymmetric "
        f"{np.median(ds.success_rate.values[~sym]):.3f}, symmetric {np.median(ds.success_rate.values[sym]):.3f}); "
        f"role ratio defined for {int(np.isfinite(ds.role_ratio.values).sum())} duplets"
    )
    return 0


def run_snapshots(args) -> int:
    from sbotlab.settings import sections

    (snap, post), config = sections.from_args(args, sections.SnapshotsConfig,
                                            sections.uses(sections.PostevalConfig, "max_collisions"))
    check_positive(args, "theta_n")
    ds = _run(args, config, snap.seed, lambda g: snapshot_dataset(g, snap.seed, args.theta_n, snap.trials_per_duplet,
                                                                  args.noise_scale, post.max_collisions),
              contracts.SNAPSHOTS)
    print(
        f"snapshots: {ds.attrs['n_recorded_success']} of {ds.attrs['n_recorded']} recorded trials succeeded; "
        f"kept {list(ds['example'].values)}"
    )
    return 0
