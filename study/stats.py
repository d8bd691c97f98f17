"""The statistics of the comparison: bootstrap confidence intervals and a rank permutation test.

Convergence steps of runs that never converged enter as inf: the median and the ranks stay
defined, and "did not converge" counts as slower than any step.

    low, high = bootstrap_ci([9000, 11000, math.inf])      # 95% CI of the median
    p = permutation_test(faster=[9000, 11000], slower=[20000, math.inf])
"""

import math

import numpy as np


def bootstrap_ci(values, statistic=np.median, n_boot=10_000, level=0.95, seed=0):
    """Percentile bootstrap confidence interval of `statistic` over `values` (seeded).

    Values may be inf (a run that did not converge): the median stays defined, and a bound
    that is inf says the data cannot rule out "not within the budget".
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    resamples = x[rng.integers(0, x.size, size=(n_boot, x.size))]  # (n_boot, n)
    stats = statistic(resamples, axis=1)
    stats = np.sort(stats)
    tail = (1 - level) / 2  # percentiles by rank, so that inf bounds stay inf (no interpolation)
    low = stats[int(np.floor(tail * n_boot))]
    high = stats[int(np.ceil((1 - tail) * n_boot)) - 1]
    return float(low), float(high)


def average_ranks(x):
    """Ranks 1..n of x, ties sharing their average rank (inf ties with inf)."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(1, x.size + 1)
    for value in np.unique(x):  # a handful of distinct values: a loop over ties is fine
        tie = x == value
        ranks[tie] = ranks[tie].mean()
    return ranks


def permutation_test(faster, slower, n_perm=20_000, seed=0):
    """One-sided p-value that `faster` tends to be smaller than `slower` (e.g. convergence steps).

    The statistic is the difference of mean ranks (slower minus faster), i.e. the Mann-Whitney
    U statistic up to a constant, so runs that never converged (inf) enter as the largest
    values. p = (1 + #permutations with a statistic >= the observed) / (1 + n_perm).
    """
    a, b = np.asarray(faster, np.float64), np.asarray(slower, np.float64)
    if a.size == 0 or b.size == 0:
        return math.nan
    ranks = average_ranks(np.concatenate([a, b]))
    observed = ranks[a.size :].mean() - ranks[: a.size].mean()
    rng = np.random.default_rng(seed)
    perms = rng.permuted(np.tile(ranks, (n_perm, 1)), axis=1)  # (n_perm, n) shuffled labels
    stats = perms[:, a.size :].mean(axis=1) - perms[:, : a.size].mean(axis=1)
    return float((1 + np.sum(stats >= observed - 1e-12)) / (1 + n_perm))
