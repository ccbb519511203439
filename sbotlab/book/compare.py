"""Verdicts: does a value measured by this build reproduce the value the paper reports?

Every comparison in the book goes through this module, so the rules are in
one place and unit-tested.  A verdict is one of

* ``reproduced``: this build's uncertainty interval meets the paper's band;
* ``not reproduced``: it lies wholly outside the band;
* ``not comparable at this scale``: the build is too small to judge (too few
  trials or generations), or there is no value at all (NaN).

The paper reports most results in words or read off a plot ("around 95 %",
"the great majority").  Each band below turns such words into numbers, and
the book prints the band beside the verdict.  Bands include their edges.

:func:`scorecard` computes the book's headline table from the datasets.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sbotlab.data import contracts, paper

from sbotlab.analysis.statistics import CI_LEVEL, binomial_ci, bootstrap_median_rate, median_ci

REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
NOT_COMPARABLE = "not comparable at this scale"
VERDICTS = (REPRODUCED, NOT_REPRODUCED, NOT_COMPARABLE)

LEVEL = CI_LEVEL  # every interval in the book is a 95 % interval
# The fewest trials behind a rate (per duplet, per condition and level) for a verdict.
MIN_TRIALS = 20
# The fewest units (duplets, successful trials, runs) a median or a share is taken over.
MIN_UNITS = 5
# "Does not depend on noise", read off Fig. 5: a spread of the curve within a tenth of the fitness scale.
FLAT_TOLERANCE = 10.0
# "Over 10 %", read off a log plot with about one point per half decade: within a factor of 3.5.
THRESHOLD_FACTOR = 3.5


@dataclass(frozen=True)
class Verdict:
    """A verdict and the reason for it, in words."""

    status: str
    reason: str = ""

    def __post_init__(self):
        if self.status not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.status!r}")

    def __str__(self) -> str:
        return self.status + (f" ({self.reason})" if self.reason else "")

    @property
    def reproduced(self) -> bool:
        return self.status == REPRODUCED


# --------------------------------------------------------------------------- intervals




# --------------------------------------------------------------------------- verdicts


def _finite(*values) -> bool:
    return all(v is not None and np.isfinite(float(v)) for v in values)


def band_verdict(value: float, low: float, high: float, band: tuple[float, float], n: int | None = None,
                 min_n: int = 1, what: str = "trials") -> Verdict:
    """Does the interval ``[low, high]`` around ``value`` meet the paper's ``band`` (edges included)?

    ``n`` counts what the interval rests on; fewer than ``min_n`` is too few to judge.
    """
    if n is not None and n < min_n:
        return Verdict(NOT_COMPARABLE, f"{what}: {n}, {min_n} needed")
    if not _finite(value, low, high):
        return Verdict(NOT_COMPARABLE, "no data")
    b_lo, b_hi = band
    if high < b_lo or low > b_hi:
        side = "below" if high < b_lo else "above"
        return Verdict(NOT_REPRODUCED, f"interval {side} the paper's band")
    return Verdict(REPRODUCED)


def rate_verdict(k: int, n: int, band: tuple[float, float], min_n: int = MIN_TRIALS) -> Verdict:
    """A share ``k`` of ``n`` against a band, through its binomial interval."""
    lo, hi = binomial_ci(k, n) if n > 0 else (float("nan"), float("nan"))
    return band_verdict(k / n if n > 0 else float("nan"), lo, hi, band, n=n, min_n=min_n)


def flat_verdict(means, half_widths, n_trials: int, tolerance: float = FLAT_TOLERANCE,
                 min_n: int = MIN_TRIALS) -> tuple[Verdict, dict]:
    """Is a curve (one mean per noise level) independent of noise?

    The curve's spread (largest minus smallest mean) is compared with the
    noise of its points: the spread that independent points with the median
    95 % half-width would show by chance (the studentized-range quantile),
    and with ``tolerance``, the resolution at which the paper's plot is read.
    The curve is flat when its spread is within the larger of the two, so a
    line that is flat to the eye is not called "dependent" merely because
    many trials make each point precise.  Returns (verdict, numbers).
    """
    from scipy.stats import studentized_range

    m = np.asarray(means, dtype=float)
    hw = np.asarray(half_widths, dtype=float)
    keep = np.isfinite(m) & np.isfinite(hw)
    info = {"spread": float("nan"), "noise": float("nan"), "allowed": float("nan"), "levels": int(keep.sum())}
    if n_trials < min_n:
        return Verdict(NOT_COMPARABLE, f"{n_trials} trials per level, {min_n} needed"), info
    if keep.sum() < 3:
        return Verdict(NOT_COMPARABLE, "fewer than 3 noise levels with data"), info
    m, hw = m[keep], hw[keep]
    sigma = float(np.median(hw)) / 1.96
    chance = float(studentized_range.ppf(LEVEL, len(m), 1e6)) * sigma
    spread = float(m.max() - m.min())
    allowed = max(chance, tolerance)
    info.update(spread=spread, noise=float(np.median(hw)), allowed=allowed)
    if spread <= allowed:
        return Verdict(REPRODUCED, f"spread {spread:.1f} within {allowed:.1f}"), info
    return Verdict(NOT_REPRODUCED, f"spread {spread:.1f}, more than {allowed:.1f}"), info


def threshold_level(levels, symmetric_mean, asymmetric_low) -> float:
    """The smallest noise level from which on the symmetric mean stays at or above the asymmetric interval.

    NaN when the symmetric line never gets there.
    """
    levels = np.asarray(levels, dtype=float)
    order = np.argsort(levels)
    levels = levels[order]
    reach = (np.asarray(symmetric_mean, dtype=float)[order] >= np.asarray(asymmetric_low, dtype=float)[order])
    for i in range(len(levels)):
        if reach[i:].all():
            return float(levels[i])
    return float("nan")


def threshold_verdict(threshold: float, paper_threshold: float, n_trials: int, never: bool = False,
                      factor: float = THRESHOLD_FACTOR, min_n: int = MIN_TRIALS) -> Verdict:
    """The noise level symmetric starts need, against the paper's, within ``factor`` either way."""
    if n_trials < min_n:
        return Verdict(NOT_COMPARABLE, f"{n_trials} trials per level, {min_n} needed")
    if never:
        return Verdict(NOT_REPRODUCED, "the symmetric line never reaches the asymmetric one")
    if not _finite(threshold):
        return Verdict(NOT_COMPARABLE, "no data")
    if threshold == 0:
        return Verdict(NOT_REPRODUCED, "symmetric starts match without noise")
    if paper_threshold / factor <= threshold <= paper_threshold * factor:
        return Verdict(REPRODUCED)
    return Verdict(NOT_REPRODUCED, f"outside {paper_threshold / factor:.2g}-{paper_threshold * factor:.2g}")


def fair_coin_ratio_high(n_successes: int, level: float = LEVEL) -> float:
    """Upper quantile of the role ratio max(X, n - X)/n of a duplet whose gripper is a fair coin flip."""
    from scipy.stats import binom

    n = int(n_successes)
    if n <= 0:
        return float("nan")
    k = np.arange(n + 1)
    ratio = np.maximum(k, n - k) / n
    order = np.argsort(ratio, kind="stable")
    cdf = np.cumsum(binom.pmf(k, n, 0.5)[order])
    return float(ratio[order][min(np.searchsorted(cdf, level + (1 - level) / 2), n)])


def count_verdict(k: int, n: int, paper_k: int, paper_n: int, generations: int, paper_generations: int,
                  min_n: int = MIN_UNITS) -> Verdict:
    """Runs reaching F = 100: the paper's rate inside this build's binomial interval.

    Runs shorter than the paper's had less time, so the count is then not comparable.
    """
    if generations < paper_generations:
        return Verdict(NOT_COMPARABLE, f"{generations:,} of {paper_generations:,} generations")
    p = paper_k / paper_n
    return band_verdict(k / n if n else float("nan"), *binomial_ci(k, n), band=(p, p), n=n, min_n=min_n,
                        what="runs")


# --------------------------------------------------------------------------- the scorecard


@dataclass
class Row:
    """One headline claim of the paper: its value, this build's, the scale, the verdict and where to look."""

    claim: str
    paper: str
    build: str
    scale: str
    verdict: Verdict
    chapter: str  # page name, e.g. "posteval"
    why: str = ""  # for "not reproduced": a page#anchor with the stated reasons, or "" (unknown)
    across_runs: str = ""  # runs whose last best controller reproduces the claim (run_findings.nc), or ""
    measured: str = ""  # a page#anchor that measures what produces this build's value, or ""


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %" if _finite(x) else "n/a"


def _ci(lo: float, hi: float, pct: bool = True) -> str:
    if not _finite(lo, hi):
        return ""
    return f" [{_pct(lo)}, {_pct(hi)}]" if pct else f" [{lo:.1f}, {hi:.1f}]"


def evolution_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage."""
    data, rows = Path(data_dir), []
    evo = contracts.load_evolution(data / "evolution.nc")
    n, k, gens = int(evo.sizes["run"]), int(evo.reached_F100.sum()), int(evo.sizes["generation"])
    pk, pn = paper.value(paper.EVOLUTION, "runs_reaching_F100"), paper.value(paper.EVOLUTION, "runs")
    pg = paper.value(paper.EVOLUTION, "generations")
    lo, hi = binomial_ci(k, n)
    rows.append(Row("runs reaching F = 100", f"{pk} of {pn} ({_pct(pk / pn)})",
                    f"{k} of {n}{_ci(lo, hi)}", f"{n} runs × {gens:,} generations",
                    count_verdict(k, n, pk, pn, gens, pg), "evolution"))
    return rows


def selection_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage."""
    data, rows = Path(data_dir), []
    sel = contracts.load_selection(data / "selection.nc")
    a = sel.attrs
    fallback = bool(sel.fallback_used)
    n_trials = int(a.get("n_trials", 0))
    rate = float(sel.chosen_success_rate) if "chosen_success_rate" in sel else float("nan")
    lo, hi = binomial_ci(round(rate * n_trials), n_trials) if _finite(rate) and n_trials else (np.nan, np.nan)
    p_first, p_last = paper.value(paper.SELECTION, "pool_generations")
    if fallback:
        verdict = Verdict(NOT_COMPARABLE, "no run reached F = 100, so the paper's pool is empty")
    else:
        verdict = Verdict(REPRODUCED, "same pool rule, same trials for every member, best mean fitness")
    rows.append(Row(
        "selection: best mean fitness among the best genotypes of the runs reaching F = 100",
        f"generations {p_first:,}-{p_last:,}, {paper.value(paper.SELECTION, 'trials'):,} trials each",
        f"run {int(sel.chosen_run)}, generation {int(sel.chosen_generation):,}; grips in {_pct(rate)}{_ci(lo, hi)}",
        f"{int(a.get('pool_size', 0)):,} genotypes × {n_trials:,} trials", verdict, "selection"))
    return rows


def posteval_claims(n_success, n_trials: int, role_ratio, symmetric) -> dict[str, tuple[str, str, Verdict]]:
    """Fig. 4's four claims for one controller: {claim: (paper's value, this controller's value, verdict)}.

    ``n_success`` and ``role_ratio`` are per duplet, ``n_trials`` the trials of
    each duplet; the chosen controller's post-evaluation and every run's best
    controller (``run_findings.nc``) are judged by this one rule.
    """
    P = paper.POSTEVAL
    sym = np.asarray(symmetric, bool)
    n_success = np.asarray(n_success)
    rr = np.asarray(role_ratio, np.float64)
    out = {}
    for name, mask in (("asymmetric", ~sym), ("symmetric", sym)):
        target = paper.value(P, f"median_success_{name}")
        med, lo, hi = bootstrap_median_rate(n_success[mask], n_trials)
        band = (target - 0.05, min(target + 0.05, 1.0))
        verdict = band_verdict(med, lo, hi, band, n=n_trials, min_n=MIN_TRIALS)
        if verdict.status != NOT_COMPARABLE and mask.sum() < MIN_UNITS:
            verdict = Verdict(NOT_COMPARABLE, f"{int(mask.sum())} duplets, {MIN_UNITS} needed")
        out[f"median success rate, {name} starts (Fig. 4a)"] = (f"about {_pct(target)}", f"{_pct(med)}{_ci(lo, hi)}",
                                                                verdict)
    med_a, lo_a, hi_a = median_ci(rr[~sym])
    v_a = band_verdict(med_a, lo_a, hi_a, (0.9, 1.0), n=int(np.median(n_success[~sym])) if (~sym).any() else 0,
                       min_n=MIN_TRIALS, what="successes per duplet (median)")
    out["median role ratio, asymmetric starts (Fig. 4b)"] = (
        f"near {_pct(paper.value(P, 'role_ratio_asymmetric'))} (read: ≥ 90 %)", f"{_pct(med_a)}{_ci(lo_a, hi_a)}", v_a)
    typical = n_success[sym][n_success[sym] > 0]
    n_typ = int(np.median(typical)) if len(typical) else 0
    coin_hi = fair_coin_ratio_high(n_typ)
    med_s, lo_s, hi_s = median_ci(rr[sym])
    v_s = band_verdict(med_s, lo_s, hi_s, (0.5, coin_hi if _finite(coin_hi) else 0.5), n=n_typ, min_n=MIN_TRIALS,
                       what="successes per duplet (median)")
    out["median role ratio, symmetric starts (Fig. 4b)"] = (
        f"about {_pct(paper.value(P, 'role_ratio_symmetric'))}"
        + (f" (fair coin: up to {_pct(coin_hi)})" if _finite(coin_hi) else ""), f"{_pct(med_s)}{_ci(lo_s, hi_s)}", v_s)
    return out


def posteval_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage."""
    pe = contracts.load_posteval(Path(data_dir) / "posteval.nc")
    sym = pe.symmetric.values.astype(bool)
    n = int(pe.sizes["trial"])
    claims = posteval_claims(pe.success.values.astype(bool).sum(axis=1), n, pe.role_ratio.values, sym)
    scale = f"{len(sym)} duplets × {n:,} trials"
    # What decides the role is measured by the role map (chapter "What sets the role").
    measured = {claim: ROLES_PAGE for claim in claims if "role ratio" in claim}
    return [Row(claim, paper_value, build, scale, verdict, "posteval", "posteval.html#where-this-build-differs-and-why",
                measured=measured.get(claim, "")) for claim, (paper_value, build, verdict) in claims.items()]


ROLES_PAGE = "roles.html#who-grips-with-the-noise-off"


def noise_claims(ns, n: int | None = None) -> dict:
    """The three claims of Fig. 5 from a noise sweep: {name: (verdict, numbers)}.

    ``ns`` holds mean_fitness and its interval per (condition, noise_scale);
    ``n``, the trials behind each point, defaults to its ``trial`` dimension.
    """
    levels = ns.noise_scale.values.astype(float)
    n = int(ns.sizes["trial"]) if n is None else int(n)
    out = {}
    for cond in ("asymmetric", "symmetric+1"):
        r = ns.sel(condition=cond)
        hw = (r.fitness_ci_high.values - r.fitness_ci_low.values) / 2
        out[cond] = flat_verdict(r.mean_fitness.values, hw, n)
    # The paper's symmetric + 1° line is flat *beside* the asymmetric one: one degree is enough.
    v, info = out["symmetric+1"]
    gap = float(np.nanmean(ns.sel(condition="asymmetric").mean_fitness.values)
                - np.nanmean(ns.sel(condition="symmetric+1").mean_fitness.values))
    info["below_asymmetric"] = gap
    if v.status == REPRODUCED and gap > info["allowed"]:
        out["symmetric+1"] = (Verdict(NOT_REPRODUCED, f"flat, but {gap:.1f} below the asymmetric line"), info)
    asym, sym = ns.sel(condition="asymmetric"), ns.sel(condition="symmetric")
    t = threshold_level(levels, sym.mean_fitness.values, asym.fitness_ci_low.values)
    order = np.sort(levels)
    info = {"threshold": t, "below": float("nan"), "n": n}
    if _finite(t):
        i = int(np.searchsorted(order, t))
        info["below"] = float(order[i - 1]) if i > 0 else float("nan")
    out["symmetric"] = (threshold_verdict(t, paper.value(paper.NOISE, "symmetric_threshold"), n,
                                          never=not _finite(t) and len(levels) > 0), info)
    return out


NOISE_CLAIMS = {
    "asymmetric": "Fig. 5: fitness of asymmetric starts does not depend on noise",
    "symmetric+1": "Fig. 5: fitness of symmetric + 1° starts (at the asymmetric level) does not depend on noise",
    "symmetric": "Fig. 5: symmetric starts need a noise factor over 10 % to match asymmetric ones",
}
RA_CLAIM = "successful trials go through a role-allocation phase"


def ra_verdict(k: int, n: int) -> Verdict:
    """"The great majority" of ``n`` successful trials (at least 75 %) went through a role-allocation phase."""
    return rate_verdict(k, n, (0.75, 1.0), min_n=MIN_TRIALS)


def noise_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage."""
    data, rows = Path(data_dir), []
    ns = contracts.load_noise_sweep(data / "noise_sweep.nc")
    claims = noise_claims(ns)
    n, L = int(ns.sizes["trial"]), int(ns.sizes["noise_scale"])
    scale = f"{L} noise levels × {n:,} trials"
    for cond in ("asymmetric", "symmetric+1"):
        v, info = claims[cond]
        build = (f"spread {info['spread']:.1f} (points ±{info['noise']:.1f})" if _finite(info["spread"]) else "n/a")
        rows.append(Row(NOISE_CLAIMS[cond], "flat",
                        build, scale, v, "noise", "noise.html#where-this-build-differs-and-why"
                        if cond == "symmetric+1" else ""))
    v, info = claims["symmetric"]
    t, below = info["threshold"], info["below"]
    if _finite(t):
        build = f"{t:g}" + (f" (between {below:g} and {t:g})" if _finite(below) else " (lowest level)")
    else:
        build = "never"
    rows.append(Row(NOISE_CLAIMS["symmetric"],
                    f"over {_pct(paper.value(paper.NOISE, 'symmetric_threshold'))}", build, scale, v, "noise",
                    "noise.html#where-this-build-differs-and-why"))
    return rows


def phase_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage."""
    data, rows = Path(data_dir), []
    ph = contracts.load_phases(data / "phases.nc")
    allg = ph.sel(group="all")
    n = int(allg.ra_skip_n.sel(outcome="success"))
    skip = float(allg.ra_skip_fraction.sel(outcome="success"))
    k = int(round((1 - skip) * n)) if _finite(skip) and n else 0
    lo, hi = binomial_ci(k, n)
    rows.append(Row(RA_CLAIM, "the great majority (read: ≥ 75 %)",
                    f"{k} of {n} ({_pct(k / n) if n else 'n/a'}){_ci(lo, hi)}", f"{n} successful trials",
                    ra_verdict(k, n), "dynamics",
                    "dynamics.html#where-this-build-differs-and-why"))
    return rows


def robot_test_rows(data_dir) -> list[Row]:
    """The scorecard's rows shown in the chapter on this stage (Table 1 in simulation)."""
    from sbotlab.stages import robot_tests as rt

    ds = contracts.load_robot_tests(Path(data_dir) / "robot_tests.nc")
    # Only the conditions that simulate a row of Table 1 are judged against it.
    if "condition_table1" in ds.coords:
        ds = ds.isel(condition=np.flatnonzero(ds.condition_table1.values != ""))
    table, rec = rt.table(ds), rt.recovery(ds)
    printed = paper.TABLE1["rows"].values()
    n_paper = paper.TABLE1["trials_per_test"]
    first_paper = [r["1st"] / n_paper for r in printed]
    band = (min(first_paper), max(first_paper))
    scale = f"{len(table)} conditions × {table[0]['trials']:,} trials"
    # First-attempt success: every condition's interval must meet the band the four real tests span.
    verdicts = [rate_verdict(r["1st"], r["trials"], band) for r in table]
    if any(v.status == NOT_COMPARABLE for v in verdicts):
        verdict = next(v for v in verdicts if v.status == NOT_COMPARABLE)
    elif all(v.reproduced for v in verdicts):
        verdict = Verdict(REPRODUCED)
    else:
        off = [r["condition"] for r, v in zip(table, verdicts) if not v.reproduced]
        verdict = Verdict(NOT_REPRODUCED, f"outside the band: {', '.join(off)}")
    build = ", ".join(f"{r['condition']} {_pct(r['1st'] / r['trials'])}" for r in table)
    rows = [Row("robot-test protocol: connected at the first attempt (Table 1)",
                f"{_pct(band[0])}-{_pct(band[1])} over the four tests", build, scale, verdict, "robot_tests",
                "robot_tests.html#where-this-build-differs-and-why")]
    # Recovery: of the trials whose first attempt failed, how many still connected.
    k, n = sum(r["connected"] for r in rec), sum(r["failed_first"] for r in rec)
    lo, hi = binomial_ci(k, n)
    rows.append(Row("robot-test protocol: robots recover from almost all inaccuracies",
                    "all but one trial connect (read: ≥ 90 % of the trials whose first attempt failed)",
                    f"{k} of {n}{_ci(lo, hi)}", scale, rate_verdict(k, n, (0.9, 1.0)), "robot_tests",
                    "robot_tests.html#where-this-build-differs-and-why"))
    # Connection in (almost) every trial.
    k = sum(r["trials"] - r["failures"] - r["unresolved"] for r in table)
    n = sum(r["trials"] for r in table)
    lo, hi = binomial_ci(k, n)
    pk, pn = paper.value(paper.REAL_ROBOTS, "successes"), paper.value(paper.REAL_ROBOTS, "trials")
    rows.append(Row("robot-test protocol: the robots connect in almost every trial",
                    f"{pk} of {pn} (read: ≥ 95 %)", f"{k} of {n}{_ci(lo, hi)}", scale,
                    rate_verdict(k, n, (0.95, 1.0)), "robot_tests", "robot_tests.html#where-this-build-differs-and-why"))
    return rows


def run_verdicts(findings, per_controller) -> dict[str, list[Verdict]]:
    """{claim: one verdict per run}: each run's best controller of the last generation read in ``run_findings.nc``.

    ``per_controller`` is ``sbotlab.analysis.records.per_controller(findings)``;
    the rules are the chosen controller's (``posteval_claims``, ``noise_claims``,
    ``ra_verdict``).
    """
    last, pc = findings.isel(generation=-1), per_controller.isel(generation=-1)
    sym = findings["symmetric"].values.astype(bool)
    n = int(findings.attrs["trials_per_duplet"])
    out: dict[str, list[Verdict]] = {}
    for i in range(last.sizes["run"]):
        verdicts = {claim: v for claim, (_, _, v) in
                    posteval_claims(last.n_success.values[i], n, pc.role_ratio.values[i], sym).items()}
        noise = noise_claims(last.isel(run=i), n=int(findings.attrs["noise_trials"]))
        verdicts.update({NOISE_CLAIMS[cond]: v for cond, (v, _) in noise.items()})
        verdicts[RA_CLAIM] = ra_verdict(int(last.ra_n_with_phase.values[i]), int(last.ra_n_success.values[i]))
        for claim, v in verdicts.items():
            out.setdefault(claim, []).append(v)
    return out


def across_runs_text(verdicts: list[Verdict]) -> str:
    """'k of n' runs reproducing a claim with its interval, and how many could not be judged."""
    judged = [v for v in verdicts if v.status != NOT_COMPARABLE]
    k, n = sum(v.reproduced for v in judged), len(judged)
    text = f"{k} of {n}{_ci(*binomial_ci(k, n))}" if n else "none judged"
    if len(judged) < len(verdicts):
        text += f" ({len(verdicts) - len(judged)} not comparable)"
    return text


def scorecard(data_dir) -> list[Row]:
    """The headline claims of the paper, each judged from the datasets in ``data_dir`` (data/<scale>/).

    Where ``run_findings.nc`` is there, each claim that one controller's
    measurements decide also says for how many runs' best controllers it holds.
    """
    data = Path(data_dir)
    rows: list[Row] = []
    rows += evolution_rows(data)
    rows += posteval_rows(data)
    rows += noise_rows(data)
    rows += phase_rows(data)
    rows += robot_test_rows(data)
    rows += selection_rows(data)
    if (data / "run_findings.nc").exists():
        from sbotlab.analysis.records import per_controller

        rf = contracts.load_run_findings(data / "run_findings.nc")
        per_run = run_verdicts(rf, per_controller(rf))
        for row in rows:
            if row.claim in per_run:
                row.across_runs = across_runs_text(per_run[row.claim])
    return rows
