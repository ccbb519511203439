"""Statistics: confidence intervals, the bootstrap, the linear discriminant and spectra.

Layer: lower (statistics).  Stage modules import it; it imports no other
module of sbotlab.
"""
from __future__ import annotations

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
BOOTSTRAP_RESAMPLES = 2000
BINOMIAL_INTERVAL = "Clopper-Pearson"  # the name of binomial_ci's interval, for captions
CI_LEVEL = 0.95
NFFT = 512


# ---------------------------------------------------------------- confidence intervals


def bootstrap_mean_ci(values, n_resamples=BOOTSTRAP_RESAMPLES, level=CI_LEVEL, seed=0):
    """Percentile bootstrap CI of the mean over the last axis: (low, high), each of the leading shape."""
    v = np.asarray(values, dtype=np.float64)
    lead = v.shape[:-1]
    n = v.shape[-1]
    flat = v.reshape(-1, n)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_resamples, n))
    q = [(1 - level) / 2, 1 - (1 - level) / 2]
    lo = np.empty(len(flat))
    hi = np.empty(len(flat))
    for i, row in enumerate(flat):
        means = row[idx].mean(axis=1)
        lo[i], hi[i] = np.quantile(means, q)
    return lo.reshape(lead), hi.reshape(lead)


def median_ci(values, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES, level: float = CI_LEVEL):
    """Median of the finite values and its percentile-bootstrap interval (resampling the values): (median, low, high)."""
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    meds = np.median(v[rng.integers(0, len(v), (resamples, len(v)))], axis=1)
    lo, hi = np.quantile(meds, _tails(level))
    return float(np.median(v)), float(lo), float(hi)


def _tails(level: float) -> list[float]:
    # 0.95 -> [0.025, 0.975] exactly ((1 - 0.95) / 2 is 0.025000000000000022 in floats)
    return [round((1 - level) / 2, 12), round((1 + level) / 2, 12)]


def paired_tie(f_member, f_chosen, z: float = Z95):
    """(mean difference, half-width, tied) of per-trial fitness on the same trials."""
    d = np.asarray(f_member, np.float64).ravel() - np.asarray(f_chosen, np.float64).ravel()
    mean = float(d.mean())
    half = float(z * d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("inf")
    return mean, half, bool(abs(mean) <= half)


def binomial_ci(k: int, n: int, level: float = CI_LEVEL) -> tuple[float, float]:
    """Clopper-Pearson (exact) interval of a share ``k`` of ``n`` ((nan, nan) when n = 0).

    The project's one interval for a share, of trials or of runs: the scorecard, the sensitivity
    study, scalability and the N-robot study all use it.  Exact rather than Wilson's because many
    shares here are of a few runs (k of 2-20) or sit at 0 % or 100 %, where it keeps its coverage.
    """
    # beta.ppf(q, a, b) of scipy.stats is betaincinv(a, b, q), bit for bit (tests/test_variants.py); scipy.special
    # alone imports in half the time, which every chapter that prints a share pays.
    from scipy.special import betaincinv

    k, n = int(k), int(n)
    if n <= 0:
        return float("nan"), float("nan")
    if not 0 <= k <= n:
        raise ValueError(f"a count of {k} out of {n} is impossible")
    a = (1 - level) / 2
    lo = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, a))
    hi = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1 - a))
    return lo, hi


def bootstrap_median_rate(successes, n_trials: int, level: float = CI_LEVEL, n_boot: int = BOOTSTRAP_RESAMPLES,
                          seed: int = 0) -> tuple[float, float, float]:
    """Median over units of a success rate, with a two-level bootstrap interval.

    ``successes`` holds one count per unit (a duplet), each out of ``n_trials``.
    Each bootstrap sample redraws the units with replacement and then each
    unit's trials (a binomial draw at its observed rate), so the interval
    covers both the spread between duplets and the sampling of their trials.
    Returns (median, low, high).
    """
    k = np.asarray(successes, dtype=float)
    k = k[np.isfinite(k)]
    if len(k) == 0 or n_trials <= 0:
        return float("nan"), float("nan"), float("nan")
    rates = k / n_trials
    rng = np.random.default_rng(seed)
    units = rng.integers(0, len(k), size=(n_boot, len(k)))
    redrawn = rng.binomial(int(n_trials), rates[units]) / n_trials
    meds = np.median(redrawn, axis=1)
    lo, hi = np.quantile(meds, _tails(level))
    return float(np.median(rates)), float(lo), float(hi)


# ---------------------------------------------------------------- spectra


def dominant_frequency(signal, fs, nfft=NFFT):
    """(frequency of the highest non-zero-frequency peak, frequencies, power) of a linearly detrended signal.

    Uses scipy.signal.periodogram with a Hann window, zero-padded to ``nfft``
    points (interpolates the peak; the resolution is still ~fs/len(signal)).
    The frequency is NaN for a constant signal.
    """
    from scipy import signal as sps

    x = np.asarray(signal, dtype=np.float64)
    n = max(int(nfft), len(x))
    f, p = sps.periodogram(x, fs=fs, window="hann", detrend="linear", nfft=n, scaling="density")
    if len(f) < 2 or not np.any(p[1:] > 1e-12 * max(1.0, np.max(np.abs(x)) ** 2)):
        return np.nan, f, p
    return float(f[1:][np.argmax(p[1:])]), f, p


# ---------------------------------------------------------------- classifier


def fit_lda(X, y, shrinkage=0.1):
    """Linear discriminant with a shrunk pooled covariance: (w, b), predict class 1 where X @ w + b > 0.

    The nearest-centroid rule in the metric of the pooled within-class
    covariance S, shrunk towards (trace S / d) I by ``shrinkage`` so that it
    stays invertible with few trials; equal class priors.
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y).astype(bool)
    m0, m1 = X[~y].mean(axis=0), X[y].mean(axis=0)
    centred = np.concatenate([X[~y] - m0, X[y] - m1])
    d = X.shape[1]
    S = centred.T @ centred / max(len(X) - 2, 1)
    scale = np.trace(S) / d
    if not scale > 0:
        scale = 1.0
    S = (1 - shrinkage) * S + shrinkage * scale * np.eye(d)
    w = np.linalg.solve(S, m1 - m0)
    return w, -0.5 * float(w @ (m0 + m1))


def predict_lda(model, X):
    w, b = model
    return np.asarray(X, np.float64) @ w + b > 0


def stratified_folds(y, folds, rng):
    """Fold index per sample, classes spread evenly over the folds."""
    y = np.asarray(y)
    fold = np.empty(len(y), np.int64)
    for cls in np.unique(y):
        idx = np.flatnonzero(y == cls)
        idx = idx[rng.permutation(len(idx))]
        fold[idx] = np.arange(len(idx)) % folds
    return fold


def cv_accuracy(X, y, folds: int = 5, shrinkage: float = 0.1, seed: int = 0):
    """Stratified ``folds``-fold accuracy of the linear discriminant; NaN when a class has fewer samples than folds.

    ``seed`` keys the assignment of samples to folds.
    """
    y = np.asarray(y).astype(int)
    counts = np.bincount(y, minlength=2)
    if len(counts) != 2 or counts.min() < folds:
        return np.nan
    X = np.asarray(X, dtype=np.float64)
    fold = stratified_folds(y, folds, np.random.default_rng(seed))
    correct = 0
    for k in range(folds):
        train, test = fold != k, fold == k
        model = fit_lda(X[train], y[train], shrinkage)
        correct += int(np.sum(predict_lda(model, X[test]) == y[test]))
    return correct / len(y)
