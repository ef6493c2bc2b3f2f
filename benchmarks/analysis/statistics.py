"""The uncertainty of bench results: a Wilson score interval for a rate, the exact
McNemar test of two controllers on the same tasks, a bootstrap interval for a median,
the interquartile mean of several training seeds with its stratified bootstrap interval,
and the paired comparison of each controller of a suite against its reference (the
suite's first controller)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054
#: Bootstrap resamples of the paired iteration difference, and their generator's seed.
RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval (low, high; fractions) of a rate of ``successes`` out
    of ``trials`` (at least one), 95 % by default."""
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, trials >= 1; got {successes}/{trials}")
    rate, z2 = successes / trials, z * z
    centre = (rate + z2 / (2 * trials)) / (1 + z2 / trials)
    half = z / (1 + z2 / trials) * math.sqrt(rate * (1 - rate) / trials + z2 / (4 * trials**2))
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends
    return low, 1.0 if successes == trials else min(1.0, centre + half)


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: the binomial test (p = 1/2) of ``only_a`` tasks
    solved by A alone against ``only_b`` solved by B alone, the discordant tasks;
    1 where there are none."""
    discordant = only_a + only_b
    tail = sum(math.comb(discordant, k) for k in range(min(only_a, only_b) + 1))
    return min(1.0, 2 * tail / 2**discordant)


def bootstrap_median_interval(
    values: np.ndarray, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """Percentile bootstrap 95 % interval (low, high; the values' unit) of the median of
    ``values`` (at least one): ``resamples`` resamples with replacement, seeded."""
    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    medians = np.median(values[rng.integers(0, len(values), (resamples, len(values)))], axis=1)
    low, high = np.percentile(medians, [2.5, 97.5])
    return float(low), float(high)


def interquartile_mean(values: np.ndarray) -> float:
    """The interquartile mean of ``values`` (at least one): the mean after cutting
    ``int(0.25 n)`` values from each end of the sorted values, as
    ``scipy.stats.trim_mean(values, 0.25)`` and rliable's IQM (Agarwal et al. 2021)."""
    values = np.sort(np.asarray(values, dtype=float).ravel())
    cut = int(0.25 * len(values))
    return float(np.mean(values[cut : len(values) - cut]))


def stratified_bootstrap_interval(
    scores: np.ndarray, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """Percentile bootstrap 95 % interval (low, high) of the IQM across runs of the
    runs' mean scores, for a ``scores`` matrix of runs (training seeds) by tasks (the
    same tasks for every run): each resample draws runs with replacement and, apart,
    tasks with replacement (the same tasks for every run drawn, as the runs were paired
    on them), seeded."""
    scores = np.asarray(scores, dtype=float)
    runs, tasks = scores.shape
    rng = np.random.default_rng(seed)
    statistics = np.empty(resamples)
    for index in range(resamples):
        drawn = scores[np.ix_(rng.integers(0, runs, runs), rng.integers(0, tasks, tasks))]
        statistics[index] = interquartile_mean(drawn.mean(axis=1))
    low, high = np.percentile(statistics, [2.5, 97.5])
    return float(low), float(high)


@dataclass(frozen=True)
class PairedComparison:
    """``other`` against ``reference`` on the tasks (seeds) of ``suite`` both ran:
    counts of tasks both solved, only one solved, neither solved; the exact McNemar
    p-value of the success difference; the median of ``other``'s iterations less the
    reference's over the tasks both solved, with its bootstrap 95 % interval (None
    where none is)."""

    suite: str
    reference: str
    other: str
    both: int
    only_reference: int
    only_other: int
    neither: int
    p_value: float
    median_iteration_difference: float | None
    interval: tuple[float, float] | None

    @property
    def tasks(self) -> int:
        return self.both + self.only_reference + self.only_other + self.neither


def _by_seed(records: list[dict[str, Any]], suite: str, controller: str) -> dict[int, dict]:
    return {r["seed"]: r for r in records if r["suite"] == suite and r["controller"] == controller}


def compare(
    records: list[dict[str, Any]], suite: str, reference: str, other: str
) -> PairedComparison | None:
    """``PairedComparison`` of ``other`` against ``reference`` on ``suite``; None when
    they share no seed."""
    first, second = _by_seed(records, suite, reference), _by_seed(records, suite, other)
    seeds = [seed for seed in first if seed in second]
    if not seeds:
        return None
    outcomes = [(first[s]["success"], second[s]["success"]) for s in seeds]
    only_reference = outcomes.count((True, False))
    only_other = outcomes.count((False, True))
    differences = np.array(
        [
            second[s]["iterations"] - first[s]["iterations"]
            for s, solved in zip(seeds, outcomes, strict=True)
            if all(solved)
        ],
        dtype=float,
    )
    return PairedComparison(
        suite,
        reference,
        other,
        both=len(differences),
        only_reference=only_reference,
        only_other=only_other,
        neither=outcomes.count((False, False)),
        p_value=mcnemar_exact(only_reference, only_other),
        median_iteration_difference=float(np.median(differences)) if len(differences) else None,
        interval=bootstrap_median_interval(differences) if len(differences) else None,
    )


def paired_comparisons(records: list[dict[str, Any]]) -> list[PairedComparison]:
    """For each suite, each of its controllers after the first against the first (the
    reference), on the seeds both ran; suites and controllers in first-seen order."""
    comparisons = []
    for suite in dict.fromkeys(r["suite"] for r in records):
        names = list(dict.fromkeys(r["controller"] for r in records if r["suite"] == suite))
        for other in names[1:]:
            comparison = compare(records, suite, names[0], other)
            if comparison is not None:
                comparisons.append(comparison)
    return comparisons
