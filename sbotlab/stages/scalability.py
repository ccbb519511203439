"""Beyond two robots: the chosen two-robot controller cloned onto N robots (section 7's open question).

The paper closes with a question it did not test: "Can the controllers we
presented in the previous sections still manage to achieve assembly if there
are more than two robots involved?", adding that nothing guarantees "the
formation of one single swarm-bot".  This stage runs the chosen controller,
unchanged, on ``scalability.n_robots`` robots (the N-robot world of
``sbotlab.engine.swarm``: nearest robot per camera sector, gripped robots stop)
``scalability.trials`` times each.

* **Starts** (``swarm.ring_starts``): the natural extension of section 5.
  The robots sit on a ring whose neighbours are ``scalability.spacing`` cm
  apart (one uniform draw per trial; 25-30 cm, the paper's start distances),
  the ring turned at random; each robot's orientation, counted from the
  direction towards the ring's centre (for N = 2: towards its partner, as in
  Fig. 2b), is drawn from Theta_8, and the initial-orientation, sensor and
  motor noise are the paper's.
* **Trial rule**: the robot-test protocol's (section 6.1): no collision
  limit, a long trial.  The time cap is the robot-test stage's
  (``robot_tests.time_cap``, read from that section, not repeated here).  A
  trial also ends when all N robots form one connected structure.
* **Measures per trial**, all from the final grip graph (``grip_step >= 0``:
  robot i grips robot j), whose undirected connected components are the
  *structures*: the time to the first grip, the number of grips, the size of
  the largest structure, whether all N robots form one structure, the number
  of structures of two or more robots, the robots left alone (in no
  structure) and the penalised collisions.
* **Shapes** (``component_shape``, ``trial_shape``): each structure is named
  by its grip graph: ``single`` (one robot), ``pair``, ``chain-k`` (a directed
  path of k robots: each grips the next), ``star-k`` (one robot gripped by
  all k - 1 others), ``tree-k`` (any other tree), ``ring-k`` (the grips close
  a loop through all k robots) and ``looped-k`` (a loop with robots hanging
  off it).  A trial's shape is the multiset of its structures, largest first,
  e.g. "chain-3", "pair + single", "star-3 + single", "2 pairs".
* **Examples** (``pick_examples``): one trial of the N closest to
  ``EXAMPLE_N`` that formed one structure (the earliest to do so; without
  one, the trial with the largest structure, earliest), and one that did
  not (the trial whose largest structure is smallest, then with the fewest
  grips, then the first), re-run alone with every step recorded for the
  animations; the re-run must give the same grips.

Layer: stage.  It imports ``sbotlab.analysis`` and the layers below, never another stage.
"""
from __future__ import annotations

from collections import Counter

import numpy as np
import xarray as xr

from sbotlab.analysis.statistics import binomial_ci, bootstrap_mean_ci, median_ci
from sbotlab.analysis.trials import load_chosen_genotype
from sbotlab.data import contracts, paper
from sbotlab.data.io import write_dataset
from sbotlab.engine import grip_graph
from sbotlab.engine.grip_graph import structures
from sbotlab.settings.arguments import UsageError, writable_output

EXAMPLES = ("structure", "failure")  # the animated trials: one that formed one structure, one that did not
EXAMPLE_N = 4  # robots in the animated trials (the configured N closest to it)
EXAMPLE_RULE = ("structure: of the N closest to 4, the trial that formed one structure earliest (without one, the "
                "trial with the largest structure, earliest); failure: of those that did not, the one whose largest "
                "structure is smallest, then with the fewest grips, then the first")
SHAPE_RULE = ("structures are the connected components of the grip graph; single, pair, chain-k (each robot grips "
              "the next), star-k (one robot gripped by all others), tree-k (other trees), ring-k (a closed loop of "
              "grips through all k), looped-k (a loop with robots hanging off it)")


# ---------------------------------------------------------------- the grip graph


def component_shape(grips) -> str:
    """The name of one structure from its own grip graph (k, k), k >= 1 (module docstring)."""
    g = grip_graph.check(grips)
    k = len(g)
    if k > 1 and len(set(structures(g).tolist())) != 1:
        raise ValueError("component_shape() takes the grip graph of one connected structure")
    if k == 1:
        return "single"
    edges, indeg = int(g.sum()), g.sum(axis=0)
    if edges == k - 1:  # a tree
        if k == 2:
            return "pair"
        if indeg.max() <= 1:  # out-degree <= 1 always: a tree with in-degree <= 1 is one directed path
            return f"chain-{k}"
        if indeg.max() == k - 1:
            return f"star-{k}"
        return f"tree-{k}"
    # one gripper per robot: a connected structure with k grips holds exactly one loop
    return f"ring-{k}" if indeg.max() == 1 else f"looped-{k}"


def _plural(name: str) -> str:
    return name + "s"


def trial_shape(grips) -> str:
    """One trial's shape: its structures' names, largest first, repeated names counted ("2 pairs", "pair + 2 singles")."""
    g = grip_graph.check(grips)
    label = structures(g)
    names = []
    for root in sorted(set(label.tolist())):
        members = np.flatnonzero(label == root)
        names.append((len(members), component_shape(g[np.ix_(members, members)])))
    counts = Counter(names)
    order = sorted(counts, key=lambda sn: (-sn[0], sn[1]))
    return " + ".join(name if counts[(size, name)] == 1 else f"{counts[(size, name)]} {_plural(name)}"
                      for size, name in order)


def graph_measures(grips) -> dict:
    """Per-trial measures of grip graphs (T, N, N): grips, largest structure, one structure, structures, robots alone."""
    g = grip_graph.check(grips)
    if g.ndim != 3:
        raise ValueError(f"graph_measures() takes (trials, N, N) grip graphs, got shape {g.shape}")
    n = g.shape[-1]
    largest = np.zeros(len(g), np.int32)
    n_structures = np.zeros(len(g), np.int32)
    for t, one in enumerate(g):
        sizes = np.bincount(structures(one), minlength=n)
        largest[t] = sizes.max()
        n_structures[t] = int((sizes >= 2).sum())
    alone = ~(g.any(axis=-1) | g.any(axis=-2))
    return {"n_grips": g.sum(axis=(-2, -1)).astype(np.int32), "largest": largest, "one_structure": largest == n,
            "n_structures": n_structures, "n_alone": alone.sum(axis=-1).astype(np.int32)}


# ---------------------------------------------------------------- the stage


def _check_config(cfg: dict, time_cap: int) -> None:
    from sbotlab.settings import config as workflow_config

    try:
        workflow_config.check_section("scalability", cfg)
        workflow_config.check({"scalability": cfg})
    except workflow_config.ConfigError as exc:
        raise UsageError(str(exc)) from exc
    if int(time_cap) < 1:
        raise UsageError(f"the time cap (robot_tests.time_cap) must be >= 1 step, got {time_cap}")


def _pad(a, n_max: int, axes, fill):
    """``a`` padded with ``fill`` to ``n_max`` along each of ``axes`` (the robot axes)."""
    a = np.asarray(a)
    pad = [(0, 0)] * a.ndim
    for ax in axes:
        pad[ax] = (0, n_max - a.shape[ax])
    return np.pad(a, pad, constant_values=fill)


def scalability(genotype, cfg: dict, time_cap: int, seed: int) -> xr.Dataset:
    """The scalability dataset of one controller (module docstring) under the ``scalability`` config ``cfg``."""
    from sbotlab.engine import swarm
    from sbotlab.engine.params import WorldParams

    _check_config(cfg, time_cap)
    dt = float(WorldParams().dt)
    ns = [int(n) for n in cfg["n_robots"]]
    n_max, n_trials = max(ns), int(cfg["trials"])
    spacing = tuple(float(s) for s in cfg["spacing"])
    per_n, runs = [], {}
    for n in ns:
        starts = swarm.ring_starts(int(seed), n, n_trials, spacing=spacing, orientations=paper.ROBOT_TEST_THETA_N)
        res = swarm.run(genotype, starts, int(time_cap))
        runs[n] = (starts, res)
        grip_step = np.asarray(res.grip_step, np.int32)
        first = np.asarray(res.first_grip_step, np.int32)
        pos = np.asarray(starts.pos, np.float32)
        neighbour = np.linalg.norm(pos - np.roll(pos, -1, axis=1), axis=-1)[:, : (n if n > 2 else 1)]
        per_n.append({
            **graph_measures(grip_step >= 0),
            "grip_step": _pad(grip_step, n_max, (1, 2), -1),
            "first_grip_step": first,
            "time_to_first_grip": np.where(first >= 0, first * dt, np.nan),
            "steps": np.asarray(res.steps, np.int32),
            "n_collisions": np.asarray(res.n_collisions, np.int32),
            "shape": np.array([trial_shape(g >= 0) for g in grip_step], dtype=object),
            "start_pos": _pad(pos, n_max, (1,), np.nan),
            "start_alpha": _pad(np.degrees(np.asarray(starts.alpha, np.float64)).astype(np.float32), n_max, (1,),
                                np.nan),
            "start_spacing": neighbour.mean(axis=1).astype(np.float64),
        })
    data = {k: np.stack([p[k] for p in per_n]) for k in per_n[0]}
    data["shape"] = data["shape"].astype(str)
    dims = {2: ("n_robots", "trial"), 3: ("n_robots", "trial", "robot"), 4: ("n_robots", "trial", "robot", "other")}
    dims_of = {k: dims[v.ndim] for k, v in data.items()}
    dims_of["start_pos"] = ("n_robots", "trial", "robot", "xy")
    ds = xr.Dataset(
        {k: (dims_of[k], v, VARIABLE_ATTRS[k]) for k, v in data.items()},
        coords={
            "n_robots": ("n_robots", np.asarray(ns, np.int64), {"long_name": "robots in the trial"}),
            "trial": ("trial", np.arange(n_trials, dtype=np.int64), {"long_name": "trial (its index in the key)"}),
            "robot": ("robot", np.arange(n_max, dtype=np.int64), {"long_name": "robot (gripping robot in grip_step)"}),
            "other": ("other", np.arange(n_max, dtype=np.int64), {"long_name": "gripped robot"}),
            "xy": ("xy", ["x", "y"]),
        },
        attrs={"time_cap_steps": int(time_cap), "dt_s": dt, "spacing_low_cm": spacing[0],
               "spacing_high_cm": spacing[1], "theta_n": int(paper.ROBOT_TEST_THETA_N), "shape_rule": SHAPE_RULE,
               "example_rule": EXAMPLE_RULE, "example_n_robots": example_n(ns)},
    )
    return ds.merge(example_traces(genotype, ds, runs, int(time_cap)))


VARIABLE_ATTRS = {
    "grip_step": {"units": "1", "long_name": "step at which robot grips other (-1: never, or no such robot)"},
    "first_grip_step": {"units": "1", "long_name": "step of the trial's first grip (-1: none)"},
    "time_to_first_grip": {"units": "s", "long_name": "time to the first grip (NaN without one)"},
    "steps": {"units": "1", "long_name": "steps the trial ran (it ends when all robots form one structure)"},
    "n_collisions": {"units": "1", "long_name": "penalised collisions"},
    "n_grips": {"units": "1", "long_name": "grips at the end of the trial"},
    "largest": {"units": "1", "long_name": "robots in the largest structure (1: no grip)"},
    "one_structure": {"long_name": "all robots form one structure"},
    "n_structures": {"units": "1", "long_name": "structures of two or more robots"},
    "n_alone": {"units": "1", "long_name": "robots left alone (in no structure) at the end"},
    "shape": {"long_name": "the trial's structures by shape, largest first"},
    "start_pos": {"units": "cm", "long_name": "robot centre at the start (NaN: no such robot)"},
    "start_alpha": {"units": "degree", "long_name": "orientation from the direction towards the ring's centre, before "
                                                    "the initial noise (NaN: no such robot)"},
    "start_spacing": {"units": "cm", "long_name": "centre distance between ring neighbours"},
}


# ---------------------------------------------------------------- the animated examples


def example_n(ns) -> int:
    """The configured number of robots the examples are drawn from: the one closest to EXAMPLE_N (the larger on a tie)."""
    ns = [int(n) for n in ns]
    return min(ns, key=lambda n: (abs(n - EXAMPLE_N), -n))


def pick_examples(ds: xr.Dataset) -> dict:
    """{example: trial index or None} among the trials of ``example_n`` robots (module docstring's rule)."""
    e = list(ds.n_robots.values).index(example_n(ds.n_robots.values))
    one = ds.one_structure.values[e]
    steps, largest, grips = ds.steps.values[e], ds.largest.values[e], ds.n_grips.values[e]
    last_grip = ds.grip_step.values[e].max(axis=(-2, -1))
    picks = {}
    if one.any():
        idx = np.flatnonzero(one)
        picks["structure"] = int(idx[np.lexsort((idx, steps[idx]))[0]])
    elif largest.max() > 1:
        idx = np.flatnonzero(largest == largest.max())
        picks["structure"] = int(idx[np.lexsort((idx, last_grip[idx]))[0]])
    else:
        picks["structure"] = None
    idx = np.flatnonzero(~one)
    picks["failure"] = int(idx[np.lexsort((idx, grips[idx], largest[idx]))[0]]) if len(idx) else None
    return picks


def _heading_deg(head) -> np.ndarray:
    """Headings in degrees from the engine's recorded headings: unit vectors (..., 2) or angles in radians."""
    h = np.asarray(head, np.float64)
    return np.degrees(np.arctan2(h[..., 1], h[..., 0]) if h.shape[-1] == 2 else h)


def example_traces(genotype, ds: xr.Dataset, runs: dict, time_cap: int) -> xr.Dataset:
    """Every step of the two example trials (``EXAMPLES``), re-run alone, as ``example_*`` variables."""
    from sbotlab.engine import swarm

    n = example_n(ds.n_robots.values)
    e = list(ds.n_robots.values).index(n)
    n_max = ds.sizes["robot"]
    starts, _ = runs[n]
    picks = pick_examples(ds)
    ends = {k: int(ds.steps.values[e, t]) for k, t in picks.items() if t is not None}
    n_steps = max(ends.values(), default=0) + 1
    pos = np.full((len(EXAMPLES), n_steps, n_max, 2), np.nan, np.float32)
    heading = np.full((len(EXAMPLES), n_steps, n_max), np.nan, np.float32)
    aperture = np.full((len(EXAMPLES), n_steps, n_max), np.nan, np.float32)
    grip_step = np.full((len(EXAMPLES), n_max, n_max), -1, np.int32)
    trial = np.full(len(EXAMPLES), -1, np.int32)
    end_step = np.full(len(EXAMPLES), -1, np.int32)
    for x, kind in enumerate(EXAMPLES):
        t = picks[kind]
        if t is None:
            continue
        one = type(starts)(*(np.asarray(f)[t: t + 1] for f in starts))
        again = swarm.run(genotype, one, time_cap, frames=True)
        want = ds.grip_step.values[e, t, :n, :n]
        if not np.array_equal(np.asarray(again.grip_step[0]), want) or int(again.steps[0]) != ends[kind]:
            raise RuntimeError(f"the {kind} example (N = {n}, trial {t}) ran differently alone")
        end = ends[kind]
        k = min(end + 1, np.asarray(again.pos).shape[1])
        pos[x, :k, :n] = np.asarray(again.pos[0])[:k]
        heading[x, :k, :n] = _heading_deg(np.asarray(again.head[0])[:k])
        aperture[x, :k, :n] = np.asarray(again.aperture[0])[:k]
        grip_step[x, :n, :n] = want
        trial[x], end_step[x] = t, end
    return xr.Dataset(
        {"example_pos": (("example", "step", "robot", "xy"), pos, {"units": "cm", "long_name": "robot centre"}),
         "example_heading": (("example", "step", "robot"), heading, {"units": "degree", "long_name": "heading"}),
         "example_aperture": (("example", "step", "robot"), aperture, {"units": "1", "long_name": "gripper aperture"}),
         "example_grip_step": (("example", "robot", "other"), grip_step,
                               {"units": "1", "long_name": "step at which robot grips other (-1: never)"}),
         "example_trial": ("example", trial, {"long_name": "the example's trial (-1: no example)"}),
         "example_end_step": ("example", end_step, {"units": "1", "long_name": "the example's last step (-1: none)"})},
        coords={"example": ("example", list(EXAMPLES), {"long_name": "kind of example trial"}),
                "step": ("step", np.arange(n_steps, dtype=np.int64))},
    )


# ---------------------------------------------------------------- summaries (the chapter's tables and figures)


def summary(ds: xr.Dataset) -> list[dict]:
    """Per number of robots: each measure with its 95 % interval.

    Shares (one structure, any grip) carry ``binomial_ci`` intervals; means (largest
    structure, grips, robots alone, collisions) percentile-bootstrap
    intervals; the time to the first grip is a median over the trials with a
    grip, with its bootstrap interval.  ``stuck`` counts the trials without
    one structure that collided in more than half of their steps: robots
    pushing against each other, every colliding step reverted.
    """
    rows = []
    for i, n in enumerate(ds.n_robots.values):
        one = ds.one_structure.values[i]
        gripped = ds.first_grip_step.values[i] >= 0
        stuck = ~one & (ds.n_collisions.values[i] > 0.5 * ds.steps.values[i])
        row = {"n_robots": int(n), "trials": int(one.size), "one_structure": int(one.sum()),
               "any_grip": int(gripped.sum()), "stuck": int(stuck.sum())}
        for key in ("one_structure", "any_grip"):
            row[f"{key}_rate"] = row[key] / row["trials"] if row["trials"] else float("nan")
            row[f"{key}_low"], row[f"{key}_high"] = binomial_ci(row[key], row["trials"])
        for key in ("largest", "n_grips", "n_alone", "n_collisions", "n_structures"):
            v = ds[key].values[i].astype(np.float64)
            lo, hi = bootstrap_mean_ci(v) if v.size else (np.nan, np.nan)
            row[key], row[f"{key}_low"], row[f"{key}_high"] = float(v.mean()) if v.size else np.nan, float(lo), float(hi)
        row["time_to_first_grip"], row["time_to_first_grip_low"], row["time_to_first_grip_high"] = median_ci(
            ds.time_to_first_grip.values[i])
        rows.append(row)
    return rows


def shape_counts(ds: xr.Dataset, n_robots: int) -> list[tuple[str, int]]:
    """(shape, trials) for the trials of ``n_robots`` robots, most frequent first (then by name)."""
    ns = [int(n) for n in ds.n_robots.values]
    if int(n_robots) not in ns:
        return []
    counts = Counter(str(s) for s in ds["shape"].values[ns.index(int(n_robots))])
    return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))


def percent(x: float) -> str:
    """A share as a percentage: whole percents, one decimal below 10 % so that a rare outcome does not read as none."""
    return f"{100 * x:.1f} %" if 0 < x < 0.1 else f"{100 * x:.0f} %"


def _share_class(low: float, high: float) -> str:
    """'most' when the 95 % interval lies above one half, 'few' when below, 'unsettled' when it holds one half."""
    return "most" if low > 0.5 else "few" if high < 0.5 else "unsettled"


def _by_class(rows, key) -> dict:
    out = {}
    for r in rows:
        out.setdefault(_share_class(r[f"{key}_low"], r[f"{key}_high"]), []).append(str(r["n_robots"]))
    return out


def _with(ns) -> str:
    return (", ".join(ns[:-1]) + " or " + ns[-1] if len(ns) > 1 else ns[0]) + " robots"


def verdict(ds: xr.Dataset) -> str:
    """A plain answer to the paper's question, written from the data: do the clones still assemble, and into one
    structure?  "Most" and "few" trials mean a 95 % interval above or below one half."""
    rows = [r for r in summary(ds) if r["n_robots"] > 2]
    if not rows:
        return "No trial had more than two robots, so this build cannot answer the question."
    grip, whole = _by_class(rows, "any_grip"), _by_class(rows, "one_structure")
    if set(grip) == {"most"}:
        answer = "Yes, the cloned controller still assembles: at every N tried, most trials form at least one grip."
    elif set(grip) == {"few"}:
        answer = "No: at every N tried, most trials end without a single grip."
    elif set(grip) == {"unsettled"}:
        answer = "This build's trials are too few to say whether most trials still form a grip."
    else:
        answer = ("Partly: " if "most" in grip else "Rarely: ") + "; ".join(f"{words} with {_with(grip[c])}" for c, words in
                                       (("most", "most trials form a grip"), ("few", "few trials form a grip"),
                                        ("unsettled", "not settled"))
                                       if c in grip) + "."
    if set(whole) == {"most"}:
        single = "And in most trials at every N all robots join into one single structure, a swarm-bot."
    elif set(whole) == {"few"}:
        single = ("But one single structure (the paper's swarm-bot) is the exception: at every N tried, most trials "
                  "end without all robots joined into one.")
    elif set(whole) == {"unsettled"}:
        single = "Whether all robots join into one single structure in most trials is not settled at this build's size."
    else:
        single = "One single structure " + "; ".join(
            f"{words} with {_with(whole[c])}" for c, words in
            (("most", "forms in most trials"), ("few", "forms in few trials"), ("unsettled", "is not settled"))
            if c in whole) + "."
    parts = [f"with {r['n_robots']} robots, {r['any_grip']} of {r['trials']} trials formed at least one grip and "
             f"{r['one_structure']} ({percent(r['one_structure_rate'])}, 95 % interval "
             f"{percent(r['one_structure_low'])}-{percent(r['one_structure_high'])}) joined all robots into one "
             f"structure; the largest structure held {r['largest']:.2f} robots on average" for r in rows]
    return answer + " " + single + " In detail: " + "; ".join(parts) + "."


# ---------------------------------------------------------------- command line


def scalability_arguments(p):
    from sbotlab.settings import sections

    p.add_argument("--selection", required=True, help="selection.nc holding the chosen genotype")
    p.add_argument("--out", required=True, help="scalability.nc to write")
    sections.add_options(p, sections.ScalabilityConfig, sections.uses(sections.RobotTestsConfig, "time_cap"))
    return run


def run(args):
    from sbotlab.settings import sections

    (sc, rt), config = sections.from_args(args, sections.ScalabilityConfig,
                                        sections.uses(sections.RobotTestsConfig, "time_cap"))
    out = writable_output(args.out)
    genotype, info = load_chosen_genotype(args.selection)
    ds = scalability(genotype, sc.section(), rt.time_cap, sc.seed)
    ds.attrs.update({f"selection_{k}": v for k, v in info.items()})
    write_dataset(ds, out, config=config, seed=sc.seed, contract=contracts.SCALABILITY)
    for r in summary(ds):
        print(f"N = {r['n_robots']}: one structure {r['one_structure']}/{r['trials']}, any grip {r['any_grip']}, "
              f"largest {r['largest']:.2f}, alone {r['n_alone']:.2f}, collisions {r['n_collisions']:.0f}")
    print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------- an evolved controller beside the cloned one

ROLES = ("grips only", "grips and is gripped", "gripped only", "alone")


def robot_roles(ds: xr.Dataset, n_robots: int) -> dict:
    """Who grips whom in the trials of ``n_robots`` robots that formed one structure.

    Returns {"trials": how many, "roles": {role: robots}, "mean_abs_alpha": {role: mean |start orientation| in
    degrees}, "common_grippee": trials in which one robot is gripped by all others}.  A robot's role is read from
    its grips: it grips another, is gripped, both, or neither (``ROLES``).
    """
    ns = [int(n) for n in ds.n_robots.values]
    out = {"trials": 0, "roles": dict.fromkeys(ROLES, 0), "mean_abs_alpha": dict.fromkeys(ROLES, float("nan")),
           "common_grippee": 0}
    if int(n_robots) not in ns:
        return out
    i, n = ns.index(int(n_robots)), int(n_robots)
    one = ds.one_structure.values[i]
    g = ds.grip_step.values[i, one][:, :n, :n] >= 0
    alpha = np.abs(ds.start_alpha.values[i, one][:, :n].astype(np.float64))
    grips, gripped = g.any(axis=2), g.any(axis=1)
    role = np.select([grips & ~gripped, grips & gripped, ~grips & gripped], ROLES[:3], ROLES[3])
    out["trials"] = int(one.sum())
    for r in ROLES:
        out["roles"][r] = int((role == r).sum())
        if out["roles"][r]:
            out["mean_abs_alpha"][r] = float(alpha[role == r].mean())
    out["common_grippee"] = int((g.sum(axis=1) == n - 1).any(axis=1).sum()) if n > 2 else 0
    return out


def assembly_time(ds: xr.Dataset, n_robots: int) -> tuple[float, float, float]:
    """Median time (s) until all ``n_robots`` robots formed one structure, over the trials that did, with its
    bootstrap 95 % interval (NaN without such a trial); a trial ends when its structure is complete."""
    ns = [int(n) for n in ds.n_robots.values]
    i = ns.index(int(n_robots))
    one = ds.one_structure.values[i]
    return median_ci(np.where(one, ds.steps.values[i] * float(ds.attrs["dt_s"]), np.nan))


def compared(evolved: xr.Dataset, cloned: xr.Dataset) -> list[dict]:
    """Per number of robots tested with both controllers: each one's ``summary`` row and assembly time."""
    rows_e = {r["n_robots"]: r for r in summary(evolved)}
    rows_c = {r["n_robots"]: r for r in summary(cloned)}
    out = []
    for n in sorted(set(rows_e) & set(rows_c)):
        out.append({"n_robots": n, "evolved": {**rows_e[n], "assembly": assembly_time(evolved, n)},
                    "cloned": {**rows_c[n], "assembly": assembly_time(cloned, n)}})
    return out


def _versus(e: dict, c: dict) -> str:
    """'higher', 'lower' or 'not distinguishable': the two one-structure shares' 95 % intervals apart or not."""
    if e["one_structure_low"] > c["one_structure_high"]:
        return "higher"
    if e["one_structure_high"] < c["one_structure_low"]:
        return "lower"
    return "not distinguishable"


def evolved_verdict(evolved: xr.Dataset, cloned: xr.Dataset, evolved_for: int, run_success) -> str:
    """A plain answer, from the data, to "does the method scale when evolution sees more robots?".

    ``run_success``: each run's last best genotype's one-structure share on the selection trials: one chosen
    controller is one draw of evolution, so the answer says how many runs got there.  "Most" runs: a share
    above one half.
    """
    rows = {r["n_robots"]: r for r in compared(evolved, cloned)}
    n = int(evolved_for)
    runs = np.asarray(run_success, np.float64)
    good = int((runs > 0.5).sum())
    if n not in rows:
        return f"The evolved controller was not tested with {n} robots, so this build cannot answer."
    e, c = rows[n]["evolved"], rows[n]["cloned"]
    side = _versus(e, c)
    head = {"higher": f"Yes, with {n} robots evolution finds a controller that joins them into one structure more "
                      f"often than the cloned two-robot controller does",
            "lower": f"No: with {n} robots the controller evolved for them joins them into one structure less often "
                     f"than the cloned two-robot controller",
            "not distinguishable": f"Not shown: with {n} robots the evolved and the cloned controller cannot be told "
                                   f"apart at this build's size"}[side]
    text = (f"{head} ({percent(e['one_structure_rate'])} [{percent(e['one_structure_low'])}-"
            f"{percent(e['one_structure_high'])}] against {percent(c['one_structure_rate'])} "
            f"[{percent(c['one_structure_low'])}-{percent(c['one_structure_high'])}] of {e['trials']} trials). ")
    text += (f"The chosen controller is one draw of evolution: {good} of {len(runs)} runs ended with a best "
             f"controller that joins all {n} robots in more than half of the selection trials.")
    others = [m for m in sorted(rows) if m != n]
    if others:
        parts = [f"{m} robots: {percent(rows[m]['evolved']['one_structure_rate'])} against "
                 f"{percent(rows[m]['cloned']['one_structure_rate'])} ({_versus(rows[m]['evolved'], rows[m]['cloned'])})"
                 for m in others]
        text += " At the other group sizes, evolved against cloned: " + "; ".join(parts) + "."
    return text
