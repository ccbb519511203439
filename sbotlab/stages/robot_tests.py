"""Table 1 in simulation: the real-robot test protocol on the chosen controller (section 6.1).

The paper tested its controller on real s-bots in four tests, G25, G30, B30
and R30 (green, blue or red LEDs; 25 or 30 cm apart; orientations from
Theta_8), under a trial rule of its own (``sbotlab.engine.protocol``).  Real robots
cannot be reproduced here; the protocol can.  Each condition runs the chosen
controller ``robot_tests.trials_per_duplet`` times on each of the 36 duplets
of Theta_8 at the condition's distance, with the condition's *perception
profile*:

* ``sim-G25`` and ``sim-G30``: the nominal sensors (the profile ``nominal``);
* ``sim-B30`` and ``sim-R30``: the profiles ``blue`` and ``red``, named sets
  of perturbations of the camera and the optical barrier.

The paper gives no calibration of the colours' effects, so the profiles'
values are assumptions (``config/config.yaml``; their reasons are in
``book/reconstruction.md``).  A profile holds any of

=========================  ==========================================================
``camera_distance_gain``   the blob distance d - R is read as gain (d - R) (1: exact)
``camera_distance_bias``   ... plus this bias, cm
``camera_range``           the camera's range, cm (nominal 50)
``angle_noise_extra``      added to the camera's angle noise, degree (uniform +-)
``gs_miss_rate``           the chance per step and robot that GS misses a turret
=========================  ==========================================================

and ``profile_world(profile, strength)`` scales each perturbation from the
nominal value (strength 0) through the profile (1) and beyond.  The sweep runs
one profile at ``robot_tests.sweep.strengths`` at 30 cm.

``robot_tests.nc`` (dims condition, duplet, trial, attempt; strength for the
sweep; example and step for the two animated examples) holds every trial's
outcome, attempts, the attempt of success, each attempt's kind (I1, I2,
success) and whether a new RA-phase came before it, the time to connection,
the time out of camera range and the collisions.

RA-phase before an attempt: the phase rule of ``sbotlab.analysis.behaviour``
(``PhaseRule``: near each other and at least one robot oscillating, for at
least ``min_ra_steps`` steps) applied to the steps between the end of the
previous attempt (the start of the trial, for the first) and the start of
this one.  It is the paper's account of recovery: "Recovering from I1 can
only be accomplished by returning to a new RA-phase".

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from sbotlab.analysis.behaviour import PhaseRule, oscillating, turning_rate
from sbotlab.analysis.trials import load_chosen_genotype
from sbotlab.data import contracts, paper
from sbotlab.data.io import write_dataset
from sbotlab.engine import orientations
from sbotlab.engine.params import ATTEMPT_KINDS, OUTCOMES, ProtocolRule, check_rule
from sbotlab.settings.arguments import UsageError, writable_output

if TYPE_CHECKING:  # the simulator loads JAX: imported where trials run, so reading a dataset does not
    from sbotlab.engine import evaluate, protocol

PROFILE_FIELDS = ("camera_distance_gain", "camera_distance_bias", "camera_range", "angle_noise_extra", "gs_miss_rate")
OUTCOME_FLAGS = {"flag_values": np.arange(len(OUTCOMES), dtype=np.int8),
                 "flag_meanings": " ".join(OUTCOMES)}
KIND_FLAGS = {"flag_values": np.arange(len(ATTEMPT_KINDS), dtype=np.int8),
              "flag_meanings": " ".join(ATTEMPT_KINDS)}
EXAMPLES = ("I1", "I2")  # recoveries animated in the chapter: a first attempt of this kind, then a grip
SWEEP_DISTANCE = 30.0  # cm: the sweep's tests start as B30 and R30 do


# ---------------------------------------------------------------- conditions


def profile_world(profile: dict, strength: float = 1.0) -> dict:
    """WorldParams overrides of a perception profile at ``strength`` (0: nominal, 1: the profile)."""
    from sbotlab.engine.params import DEG, WorldParams

    unknown = sorted(set(profile) - set(PROFILE_FIELDS))
    if unknown:
        raise ValueError(f"perception profile names unknown field(s) {', '.join(unknown)}; "
                         f"known: {', '.join(PROFILE_FIELDS)}")
    s = float(strength)
    if not np.isfinite(s) or s < 0:
        raise ValueError(f"profile strength must be a finite number >= 0, got {strength!r}")
    nominal = WorldParams()
    out = {}
    if "camera_distance_gain" in profile:
        out["camera_distance_gain"] = 1.0 + s * (float(profile["camera_distance_gain"]) - 1.0)
    if "camera_distance_bias" in profile:
        out["camera_distance_bias"] = s * float(profile["camera_distance_bias"])
    if "camera_range" in profile:
        out["camera_range"] = max(1.0, nominal.camera_range + s * (float(profile["camera_range"]) - nominal.camera_range))
    if "angle_noise_extra" in profile:
        out["angle_noise"] = nominal.angle_noise + s * float(profile["angle_noise_extra"]) * DEG
    if "gs_miss_rate" in profile:
        out["gs_miss_rate"] = min(1.0, s * float(profile["gs_miss_rate"]))
    return out


def ordered_conditions(conditions: dict) -> list[str]:
    """Condition names in Table 1's row order (those simulating no row last, by name)."""
    rows = list(paper.TABLE1["rows"])
    rank = lambda n: (rows.index(conditions[n]["table1"]) if conditions[n].get("table1") in rows else len(rows), n)  # noqa: E731
    return sorted(conditions, key=rank)


def rule_from_config(cfg: dict) -> ProtocolRule:
    """The ProtocolRule of the ``robot_tests`` config section."""
    return check_rule(ProtocolRule(
        time_cap=int(cfg["time_cap"]), lost_steps=int(cfg["lost_steps"]), max_attempts=int(cfg["max_attempts"])))


def start_trials(seed: int, distance: float, trials_per_duplet: int) -> evaluate.Trials:
    """Theta_8 x ``trials_per_duplet`` trials at ``distance`` cm, keyed by (seed, distance in um, duplet, repeat).

    Every condition (and the sweep) that starts at the same distance runs the
    same trials, initial noise and noise streams included: conditions differ
    only by their perception profile and collision response, so comparisons
    between them are paired, and adding, removing or reordering a condition
    changes no other condition's trials.
    """
    from sbotlab.engine import evaluate

    d = float(distance)
    return evaluate.make_trials(seed, orientations.duplets(paper.ROBOT_TEST_THETA_N), int(trials_per_duplet),
                                stream=(round(d * 1000),), distance_range=(d, d))


# ---------------------------------------------------------------- per-trial measures


def ra_before_attempts(res: protocol.Result, dt: float, rule: PhaseRule = PhaseRule()) -> np.ndarray:
    """(N, max_attempts) int8: 1 if an RA-phase came before the attempt, 0 if not, -1 for no attempt."""
    omega = turning_rate(np.moveaxis(res.heading, -1, 1), dt)  # (N, robot, steps)
    ra_step = (res.distance < rule.near_distance) & np.any(oscillating(omega, rule), axis=1)  # (N, steps)
    csum = np.concatenate([np.zeros((len(ra_step), 1), np.int64), np.cumsum(ra_step, axis=1)], axis=1)
    prev_end = np.concatenate([np.zeros((len(ra_step), 1), np.int64), res.end[:, :-1]], axis=1)
    start = np.maximum(res.start, 0)
    lo = np.clip(prev_end, 0, ra_step.shape[1])
    hi = np.clip(start, 0, ra_step.shape[1])
    steps = np.take_along_axis(csum, hi, axis=1) - np.take_along_axis(csum, lo, axis=1)
    out = (steps >= rule.min_ra_steps).astype(np.int8)
    return np.where(res.start >= 0, out, -1).astype(np.int8)


def _grid(a, n_duplets: int):
    """(N, ...) arrays in make_trials' order (duplet-major, repeat-minor) -> (duplet, trial, ...)."""
    a = np.asarray(a)
    return a.reshape((n_duplets, -1) + a.shape[1:])


def trial_measures(res: protocol.Result, dt: float, n_duplets: int) -> dict:
    """The per-trial variables of one condition, shaped (duplet, trial[, attempt])."""
    success = res.outcome == OUTCOMES.index("success")
    success_attempt = np.where(success, res.attempts, 0)
    return {
        "outcome": _grid(res.outcome, n_duplets),
        "gripper": _grid(res.gripper, n_duplets),
        "attempts": _grid(res.attempts.astype(np.int16), n_duplets),
        "success_attempt": _grid(success_attempt.astype(np.int16), n_duplets),
        "end_step": _grid(res.end_step.astype(np.int32), n_duplets),
        "time_to_connection": _grid(np.where(success, res.end_step * dt, np.nan), n_duplets),
        "time_out_of_range": _grid(res.out_of_range * dt, n_duplets),
        "n_collisions": _grid(res.n_collisions.astype(np.int32), n_duplets),
        "attempt_kind": _grid(res.kind, n_duplets),
        "attempt_start": _grid(res.start, n_duplets),
        "attempt_end": _grid(res.end, n_duplets),
        "ra_before": _grid(ra_before_attempts(res, dt), n_duplets),
    }


VARIABLE_ATTRS = {
    "outcome": {"long_name": "trial outcome", **OUTCOME_FLAGS},
    "gripper": {"long_name": "gripping robot: 0 L, 1 R, -1 none"},
    "attempts": {"units": "1", "long_name": "grip attempts"},
    "success_attempt": {"units": "1", "long_name": "attempt at which the robots connected (0: none)"},
    "end_step": {"units": "1", "long_name": "steps the trial ran"},
    "time_to_connection": {"units": "s", "long_name": "time to the grip (NaN without one)"},
    "time_out_of_range": {"units": "s", "long_name": "time the partner was out of camera range"},
    "n_collisions": {"units": "1", "long_name": "penalised collisions"},
    "attempt_kind": {"long_name": "kind of the attempt: failed (I1, I2) or successful", **KIND_FLAGS},
    "attempt_start": {"units": "1", "long_name": "first step of the attempt's engagement (-1: no attempt)"},
    "attempt_end": {"units": "1", "long_name": "last step of the attempt (-1: no attempt)"},
    "ra_before": {"long_name": "an RA-phase came between the previous attempt (or the start) and this one",
                  "flag_values": np.array([-1, 0, 1], np.int8), "flag_meanings": "no_attempt no yes"},
}
SWEEP_VARS = ("outcome", "success_attempt", "attempts", "attempt_kind")


# ---------------------------------------------------------------- the stage


def _check_config(cfg: dict) -> None:
    """The ``robot_tests`` section against the workflow's schema and cross-checks (UsageError naming the key)."""
    from sbotlab.settings import config as workflow_config

    try:
        workflow_config.check_section("robot_tests", cfg)
        workflow_config.check({"robot_tests": cfg})
    except workflow_config.ConfigError as exc:
        raise UsageError(str(exc)) from exc


def robot_tests(genotype, cfg: dict, seed: int) -> xr.Dataset:
    """The robot-test dataset of one controller (module docstring) under the ``robot_tests`` config ``cfg``."""
    from sbotlab.engine import protocol
    from sbotlab.engine.params import WorldParams

    _check_config(cfg)
    rule = rule_from_config(cfg)
    dt = WorldParams().dt
    names = ordered_conditions(cfg["conditions"])
    n_rep = int(cfg["trials_per_duplet"])
    duplets = orientations.duplets(paper.ROBOT_TEST_THETA_N)
    per_cond, results = [], {}
    for name in names:
        cond = cfg["conditions"][name]
        trials = start_trials(seed, cond["distance"], n_rep)
        world = profile_world(cfg["profiles"][cond["profile"]] or {})
        cond_rule = rule._replace(reposition_gap=float(cond.get("reposition_gap", 0.0)))
        res = protocol.run(genotype, trials, cond_rule, world)
        results[name] = (trials, cond_rule, world, res)
        per_cond.append(trial_measures(res, dt, len(duplets)))
    data = {k: np.stack([c[k] for c in per_cond]) for k in per_cond[0]}

    sweep = cfg["sweep"]
    strengths = np.asarray(sweep["strengths"], float)
    sweep_trials = start_trials(seed, SWEEP_DISTANCE, n_rep)
    sweep_data = []
    for s in strengths:
        res = protocol.run(genotype, sweep_trials, rule, profile_world(cfg["profiles"][sweep["profile"]] or {}, s))
        m = trial_measures(res, dt, len(duplets))
        sweep_data.append({k: m[k] for k in SWEEP_VARS})

    d3, d4 = ("condition", "duplet", "trial"), ("condition", "duplet", "trial", "attempt")
    variables = {k: ((d4 if v.ndim == 4 else d3), v, VARIABLE_ATTRS[k]) for k, v in data.items()}
    for k in SWEEP_VARS:
        v = np.stack([s[k] for s in sweep_data])
        dims = ("strength", "duplet", "trial") + (("attempt",) if v.ndim == 4 else ())
        variables[f"sweep_{k}"] = (dims, v, {**VARIABLE_ATTRS[k], "long_name": "sweep: " + VARIABLE_ATTRS[k]["long_name"]})
    ds = xr.Dataset(
        variables,
        coords={
            "condition": ("condition", names, {"long_name": "simulated robot test"}),
            "condition_distance": ("condition", [float(cfg["conditions"][n]["distance"]) for n in names],
                                   {"units": "cm", "long_name": "initial centre distance"}),
            "condition_profile": ("condition", [cfg["conditions"][n]["profile"] for n in names],
                                  {"long_name": "perception profile"}),
            "condition_table1": ("condition", [cfg["conditions"][n].get("table1", "") for n in names],
                                 {"long_name": "the row of the paper's Table 1 the condition simulates ('' if none)"}),
            "condition_reposition_gap": ("condition", [float(cfg["conditions"][n].get("reposition_gap", 0.0))
                                                       for n in names],
                                         {"units": "cm", "long_name": "gap the robots are moved apart to after a "
                                                                      "penalised collision (0: the step is only reverted)"}),
            "duplet": ("duplet", np.arange(len(duplets))),
            "alpha": ("duplet", np.degrees(duplets[:, 0]), {"units": "degree", "long_name": "orientation of s-bot L"}),
            "beta": ("duplet", np.degrees(duplets[:, 1]), {"units": "degree", "long_name": "orientation of s-bot R"}),
            "symmetric": ("duplet", orientations.is_symmetric(duplets), {"long_name": "alpha == beta"}),
            "trial": ("trial", np.arange(n_rep), {"long_name": "trial of the duplet (its repeat in the key)"}),
            "attempt": ("attempt", np.arange(1, rule.max_attempts + 1), {"long_name": "grip attempt number"}),
            "strength": ("strength", strengths, {"long_name": f"strength of the perception profile "
                                                              f"{sweep['profile']!r} (0 nominal, 1 as defined)"}),
        },
        attrs={"time_cap_steps": rule.time_cap, "lost_steps": rule.lost_steps, "attempt_gap_cm": rule.attempt_gap,
               "release_gap_cm": rule.release_gap, "dt_s": float(dt), "sweep_profile": sweep["profile"],
               "sweep_distance_cm": SWEEP_DISTANCE,
               "profiles": json.dumps({k: dict(v or {}) for k, v in cfg["profiles"].items()}, sort_keys=True)},
    )
    return ds.merge(example_traces(genotype, ds, results))


def pick_example(ds: xr.Dataset, kind: str):
    """(condition, duplet, trial) of a trial whose first attempt failed as ``kind`` and that then connected; None if none.

    Among such trials, the one connecting at the fewest attempts, then the earliest, then the first in the dataset.
    """
    first = ds.attempt_kind.isel(attempt=0).values
    ok = (first == ATTEMPT_KINDS.index(kind)) & (ds.outcome.values == OUTCOMES.index("success"))
    idx = np.argwhere(ok)
    if len(idx) == 0:
        return None
    att = ds.success_attempt.values[ok]
    t = ds.end_step.values[ok]
    best = np.lexsort((t, att))[0]
    return tuple(int(i) for i in idx[best])


def example_traces(genotype, ds: xr.Dataset, results: dict) -> xr.Dataset:
    """Full recordings of one I1 and one I2 recovery (``EXAMPLES``), as ``example_*`` variables."""
    from sbotlab.engine import protocol

    picks = [(kind, pick_example(ds, kind)) for kind in EXAMPLES]
    found = [(kind, p) for kind, p in picks if p is not None]
    n_steps = max([int(ds.end_step.values[p]) for _, p in found], default=0) + 1
    pos = np.full((len(EXAMPLES), n_steps, 2, 2), np.nan, np.float32)
    heading = np.full((len(EXAMPLES), n_steps, 2), np.nan, np.float32)
    aperture = np.full((len(EXAMPLES), n_steps, 2), np.nan, np.float32)
    collision = np.zeros((len(EXAMPLES), n_steps), bool)
    meta = {k: np.full(len(EXAMPLES), -1, np.int32) for k in ("condition_index", "duplet", "trial", "gripper", "end_step")}
    for e, (kind, p) in enumerate(picks):
        if p is None:
            continue
        c, d, r = p
        trials, rule, world, res = results[str(ds.condition.values[c])]
        row = d * ds.sizes["trial"] + r
        end = int(res.end_step[row])
        again, frames = protocol.run_frames(genotype, trials.subset([row]), rule, world)
        if int(again.end_step[0]) != end or int(again.gripper[0]) != int(res.gripper[row]):
            raise RuntimeError(f"the {kind} example ran differently alone (end {int(again.end_step[0])} vs {end})")
        pos[e, : end + 1] = frames["pos"][0, : end + 1]
        heading[e, : end + 1] = frames["heading"][0, : end + 1]
        aperture[e, : end + 1] = frames["aperture"][0, : end + 1]
        collision[e, : end + 1] = frames["collision"][0, : end + 1]
        for k, v in zip(meta, (c, d, r, int(res.gripper[row]), end)):
            meta[k][e] = v
    return xr.Dataset(
        {
            "example_pos": (("example", "step", "robot", "xy"), pos, {"units": "cm", "long_name": "turret centre"}),
            "example_heading": (("example", "step", "robot"), heading, {"units": "degree", "long_name": "heading"}),
            "example_aperture": (("example", "step", "robot"), aperture, {"units": "1", "long_name": "gripper aperture"}),
            "example_collision": (("example", "step"), collision, {"long_name": "penalised collision in the step"}),
            **{f"example_{k}": ("example", v, {"long_name": f"example trial's {k.replace('_', ' ')} (-1: no example)"})
               for k, v in meta.items()},
        },
        coords={"example": ("example", list(EXAMPLES), {"long_name": "kind of the failed first attempt"}),
                "step": ("step", np.arange(n_steps))},
    )


def as_snapshots(ds: xr.Dataset, kind: str) -> xr.Dataset:
    """One example as a snapshots-like dataset (``sbotlab.plots.trial``): dims trial (1 or 0), step."""
    e = list(ds.example.values).index(kind)
    end = int(ds.example_end_step.values[e])
    if end < 0:
        return xr.Dataset(coords={"example": ("trial", [])})
    d = int(ds.example_duplet.values[e])
    one = lambda v: (("trial",) + ds[v].dims[1:], ds[v].values[e: e + 1])  # noqa: E731
    return xr.Dataset(
        {"pos": one("example_pos"), "heading": one("example_heading"), "aperture": one("example_aperture"),
         "collision": one("example_collision"),
         "gripper": ("trial", ds.example_gripper.values[e: e + 1]), "end_step": ("trial", [end]),
         "n_collisions": ("trial", [int(ds.example_collision.values[e].sum())]),
         "alpha": ("trial", [float(ds.alpha.values[d])]), "beta": ("trial", [float(ds.beta.values[d])])},
        coords={"example": ("trial", [kind])},
    )


# ---------------------------------------------------------------- summaries (the chapter's tables)


def table(ds: xr.Dataset) -> list[dict]:
    """Table 1's columns for each condition: successes per attempt (1st, 2nd, 3rd, later) with the
    kinds of the failed attempts before them, failures and unresolved trials (counts)."""
    rows = []
    for c in range(ds.sizes["condition"]):
        outcome = ds.outcome.values[c].ravel()
        att = ds.success_attempt.values[c].ravel()
        kinds = ds.attempt_kind.values[c].reshape(len(outcome), -1)
        row = {"condition": str(ds.condition.values[c]), "trials": len(outcome)}
        for k, label in ((1, "1st"), (2, "2nd"), (3, "3rd")):
            sel = att == k
            row[label] = int(sel.sum())
            for kind in ("I1", "I2"):
                row[f"{label} {kind}"] = int((kinds[sel] == ATTEMPT_KINDS.index(kind)).sum())
        row["later"] = int((att > 3).sum())
        row["failures"] = int((outcome == OUTCOMES.index("failure")).sum())
        row["unresolved"] = int((outcome == OUTCOMES.index("unresolved")).sum())
        rows.append(row)
    return rows


def recovery(ds: xr.Dataset) -> list[dict]:
    """Per condition: trials whose first attempt failed, how many still connected, and how many of
    those went through a new RA-phase before their second attempt."""
    rows = []
    for c in range(ds.sizes["condition"]):
        first = ds.attempt_kind.values[c, ..., 0].ravel()
        failed_first = np.isin(first, [ATTEMPT_KINDS.index(k) for k in ("I1", "I2")])
        connected = failed_first & (ds.outcome.values[c].ravel() == OUTCOMES.index("success"))
        ra_second = ds.ra_before.values[c, ..., 1].ravel() == 1 if ds.sizes["attempt"] > 1 else np.zeros_like(first, bool)
        rows.append({"condition": str(ds.condition.values[c]), "failed_first": int(failed_first.sum()),
                     "connected": int(connected.sum()), "new_ra": int((connected & ra_second).sum()),
                     "first_I1": int((first == ATTEMPT_KINDS.index("I1")).sum()),
                     "first_I2": int((first == ATTEMPT_KINDS.index("I2")).sum())})
    return rows


def attempt_ra(ds: xr.Dataset) -> dict:
    """For failed attempts of each kind (all conditions): how many had an RA-phase before them."""
    kinds, ra = ds.attempt_kind.values, ds.ra_before.values
    out = {}
    for kind in ("I1", "I2", "success"):
        sel = kinds == ATTEMPT_KINDS.index(kind)
        out[kind] = (int(sel.sum()), int((ra[sel] == 1).sum()))
    return out


def sweep_summary(ds: xr.Dataset) -> dict:
    """Per sweep strength: trials, first-attempt successes, all successes, failures, unresolved, I1 and I2 attempts."""
    o = ds.sweep_outcome.values.reshape(ds.sizes["strength"], -1)
    a = ds.sweep_success_attempt.values.reshape(o.shape)
    k = ds.sweep_attempt_kind.values.reshape(o.shape + (-1,))
    return {
        "strength": ds.strength.values.astype(float),
        "trials": np.full(len(o), o.shape[1]),
        "first": (a == 1).sum(axis=1),
        "success": (o == OUTCOMES.index("success")).sum(axis=1),
        "failure": (o == OUTCOMES.index("failure")).sum(axis=1),
        "unresolved": (o == OUTCOMES.index("unresolved")).sum(axis=1),
        "I1": (k == ATTEMPT_KINDS.index("I1")).sum(axis=(1, 2)),
        "I2": (k == ATTEMPT_KINDS.index("I2")).sum(axis=(1, 2)),
    }


# ---------------------------------------------------------------- command line


def robot_tests_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True, help="selection.nc holding the chosen genotype")
    p.add_argument("--out", required=True, help="robot_tests.nc to write")
    sections.add_options(p, sections.RobotTestsConfig)
    return run


def run(args):
    from sbotlab.settings import sections

    (rt,), config = sections.from_args(args, sections.RobotTestsConfig)
    out = writable_output(args.out)
    genotype, info = load_chosen_genotype(args.selection)
    ds = robot_tests(genotype, rt.section(), rt.seed)
    ds.attrs.update({f"selection_{k}": v for k, v in info.items()})
    write_dataset(ds, out, config=config, seed=rt.seed, contract=contracts.ROBOT_TESTS)
    for row in table(ds):
        n = row["trials"]
        print(f"{row['condition']:>8}: 1st {row['1st']}/{n}, 2nd {row['2nd']}, 3rd {row['3rd']}, later {row['later']}, "
              f"failures {row['failures']}, unresolved {row['unresolved']}")
    print(f"wrote {out}")
    return 0
