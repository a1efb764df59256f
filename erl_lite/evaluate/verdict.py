"""Verdicts from one statistic per seed, with an interval over seeds.

Training here is chaotic: another seed, CPU or kernel gives another run. So a claim is judged on
one number per seed, and the verdict comes from an interval over the seeds, not from their mean:

* **a rate** (:func:`rate_verdict`), for a claim about each run (Figure 3: "the representation orders
  the maze"): how many of the n seeds do it, and the Wilson score interval of that fraction
  (:func:`wilson`, from ``scipy.stats.binomtest``). It stays inside [0, 1] and, unlike a bootstrap of
  the seeds, does not collapse to [1, 1] when every seed succeeds: 3 of 3 seeds is [0.44, 1] at 95 %.
  The paper shows single runs, so its claim is read as "a run does this": it **reproduces** when the
  interval lies above :data:`MOST` (more than half the runs do it), **does not reproduce** when it lies
  below, and is **inconclusive at n seeds** otherwise;
* **a mean** (:func:`mean_verdict`), for a comparison (ours minus a baseline, per seed): the
  percentile bootstrap interval of the mean over seeds (``scipy.stats.bootstrap``, a fixed generator
  so the book's numbers repeat), above or below a margin; :func:`difference_verdict` is the same for
  the difference of two sets of runs' means (ERL's seeds against an ablation's), each resampled apart.

An inconclusive verdict says how many seeds would decide it if the measured rate (or mean and spread)
held: :attr:`Verdict.seeds_needed`. Several checks of one claim (three mazes) combine with
:func:`all_of`. scipy rather than rliable: each verdict is one task's per-seed values, where rliable's
stratified bootstrap over tasks is scipy's bootstrap, and rliable would bring arch, pandas and seaborn.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

CONFIDENCE = 0.95
"""Coverage of every interval of the book."""
MOST = 0.5
"""The rate a claim about each run must be shown to exceed: more than half the runs."""
REPRODUCES, FAILS, INCONCLUSIVE = "reproduces", "does not reproduce", "inconclusive"
CLASSES = (REPRODUCES, FAILS, INCONCLUSIVE)
MAX_SEEDS = 10_000


def _seeds(n: int) -> str:
    return f"{n} seed" if n == 1 else f"{n} seeds"


@dataclass(frozen=True)
class Verdict:
    """A verdict on n per-seed values: its class, the estimate and its interval."""

    status: str
    """one of :data:`CLASSES`"""
    estimate: float
    """the rate (successes / n) or the mean"""
    low: float
    high: float
    """the interval at :data:`CONFIDENCE`"""
    n: int
    """seeds"""
    successes: int | None = None
    """a rate: how many seeds succeed (None for a mean)"""
    seeds_needed: int | None = None
    """inconclusive: the fewest seeds at which the measured rate (mean and spread) would decide; None if
    decided, or if no number of seeds would (a rate exactly at the threshold, a mean exactly at the margin)"""

    def to_dict(self) -> dict:
        """The verdict as JSON gives it back: its fields and its label."""
        from dataclasses import asdict

        return dict(asdict(self), label=self.label)

    @property
    def label(self) -> str:
        """``reproduces``, ``does not reproduce`` or ``inconclusive at n seeds``."""
        return f"{INCONCLUSIVE} at {_seeds(self.n)}" if self.status == INCONCLUSIVE else self.status

    def describe(self, digits: int = 2) -> str:
        """The numbers, in words: ``7 of 10 seeds (95 % interval 0.40-0.89)`` or ``0.12 (95 % interval ...)``."""
        ci = f"{CONFIDENCE:.0%} interval {self.low:.{digits}f} to {self.high:.{digits}f}"
        head = (f"{self.successes} of {_seeds(self.n)}" if self.successes is not None
                else f"{self.estimate:+.{digits}f} over {_seeds(self.n)}")
        if not np.isfinite(self.low):
            return f"{head} (no interval: one seed)"
        tail = "" if self.seeds_needed is None else f"; about {self.seeds_needed} seeds would decide it"
        return f"{head} ({ci}{tail})"


def wilson(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of ``successes`` out of ``n`` (``scipy.stats.binomtest``'s)."""
    from scipy.stats import binomtest

    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1, got {successes} of {n}")
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def _rate_class(low: float, high: float, threshold: float) -> str:
    return REPRODUCES if low > threshold else FAILS if high < threshold else INCONCLUSIVE


def seeds_to_decide_rate(rate: float, threshold: float = MOST, confidence: float = CONFIDENCE) -> int | None:
    """The fewest seeds n at which round(rate * n) successes give a Wilson interval that excludes ``threshold``;
    None if none up to :data:`MAX_SEEDS` does (``rate`` at the threshold)."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"rate must be in [0, 1], got {rate}")
    n = 1
    while n <= MAX_SEEDS:
        if _rate_class(*wilson(round(rate * n), n, confidence), threshold) != INCONCLUSIVE:
            return n
        n = n + 1 if n < 200 else int(n * 1.1)
    return None


def rate_verdict(per_seed: Sequence[bool], threshold: float = MOST, confidence: float = CONFIDENCE) -> Verdict:
    """The verdict on a claim about each run from whether each seed's run does it ([n] booleans)."""
    ok = [bool(x) for x in per_seed]
    if not ok:
        raise ValueError("rate_verdict needs at least one seed")
    k, n = sum(ok), len(ok)
    low, high = wilson(k, n, confidence)
    status = _rate_class(low, high, threshold)
    needed = seeds_to_decide_rate(k / n, threshold, confidence) if status == INCONCLUSIVE else None
    return Verdict(status, k / n, low, high, n, successes=k, seeds_needed=needed)


def _bootstrap_verdict(samples: tuple, statistic, margin: float, confidence: float, resamples: int) -> Verdict:
    """The verdict on "``statistic`` of the per-seed ``samples`` exceeds ``margin``": its percentile
    bootstrap interval, each sample resampled on its own (a fixed generator); ``seeds_needed`` from the
    normal approximation, z^2 (sum of the samples' variances) / (estimate - margin)^2 seeds per sample."""
    from scipy.stats import bootstrap, norm

    estimate, n = float(statistic(*samples, axis=-1)), int(min(x.size for x in samples))
    if n < 2:  # one seed has no spread to resample
        return Verdict(INCONCLUSIVE, estimate, float("nan"), float("nan"), n)
    if all(np.ptp(x) == 0.0 for x in samples):  # every seed the same: the interval is the point
        low = high = estimate
    else:
        ci = bootstrap(samples, statistic, confidence_level=confidence, n_resamples=resamples,
                       method="percentile", vectorized=True, rng=np.random.default_rng(0)).confidence_interval
        low, high = float(ci.low), float(ci.high)
    status = _rate_class(low, high, margin)
    needed = None
    if status == INCONCLUSIVE and estimate != margin:
        z = norm.ppf(0.5 + confidence / 2)
        spread = sum(x.var(ddof=1) for x in samples)
        needed = max(n + 1, math.ceil(z * z * spread / (estimate - margin) ** 2))
    return Verdict(status, estimate, low, high, n, seeds_needed=needed)


def _per_seed(values, name: str) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size < 1 or not np.isfinite(x).all():
        raise ValueError(f"{name} needs finite per-seed values, got {values!r}")
    return x


def mean_verdict(values: Sequence[float], margin: float = 0.0, confidence: float = CONFIDENCE,
                 resamples: int = 9_999) -> Verdict:
    """The verdict on "the mean of ``values`` ([n] per-seed numbers) exceeds ``margin``": the percentile
    bootstrap interval of the mean over seeds, above the margin (reproduces), below it (does not), or
    across it (inconclusive; ``seeds_needed`` from the normal approximation, (z sd / |mean - margin|)^2).
    One seed: inconclusive, with no interval."""
    x = _per_seed(values, "mean_verdict")
    return _bootstrap_verdict((x,), lambda u, axis: u.mean(axis), margin, confidence, resamples)


def difference_verdict(a: Sequence[float], b: Sequence[float], margin: float = 0.0,
                       confidence: float = CONFIDENCE, resamples: int = 9_999) -> Verdict:
    """The verdict on "mean(a) - mean(b) exceeds ``margin``" for two sets of runs ([n_a], [n_b] per-seed
    values): the percentile bootstrap interval of the difference, each set resampled on its own. A set of
    one seed has no spread to resample: inconclusive, with no interval. ``seeds_needed``: seeds per set
    at which the measured spreads would decide, z^2 (sd_a^2 + sd_b^2) / (difference - margin)^2."""
    x, y = _per_seed(a, "difference_verdict"), _per_seed(b, "difference_verdict")
    return _bootstrap_verdict((x, y), lambda u, v, axis: u.mean(axis) - v.mean(axis), margin, confidence,
                              resamples)


def bootstrap_band(ys, confidence: float = CONFIDENCE, resamples: int = 2_000) -> tuple[np.ndarray, np.ndarray]:
    """The percentile bootstrap interval of the mean over seeds at every point of a curve: ys [S, T] ->
    (low [T], high [T]). It stays between the seeds' smallest and largest values (inside [0, 1] for a
    rate), where a normal band (mean +- 1.96 sd / sqrt(S)) spills over; a fixed generator. One seed:
    the curve itself."""
    y = np.atleast_2d(np.asarray(ys, dtype=float))
    if y.shape[0] < 2:
        return y[0].copy(), y[0].copy()
    idx = np.random.default_rng(0).integers(0, y.shape[0], size=(resamples, y.shape[0]))  # [B, S]
    means = np.nanmean(y[idx], axis=1)  # [B, T]
    tail = 100 * (1 - confidence) / 2
    return np.nanpercentile(means, tail, axis=0), np.nanpercentile(means, 100 - tail, axis=0)


def all_of(verdicts: Sequence[Verdict]) -> str:
    """The class of a claim that needs every check (Verdicts, or their classes): reproduces if all do,
    does not reproduce if any does not, else inconclusive."""
    statuses = [getattr(v, "status", v) for v in verdicts]
    if not statuses:
        raise ValueError("all_of needs at least one verdict")
    return REPRODUCES if all(s == REPRODUCES for s in statuses) else FAILS if FAILS in statuses else INCONCLUSIVE
