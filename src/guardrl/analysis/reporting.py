"""What the field's reporting practice adds beside the verdicts (rliable; Patterson et al. 2024).

The verdicts (:mod:`guardrl.analysis.claims`) answer the paper's yes/no questions. This module
describes the same final-window evaluations the way Agarwal et al. ("Deep RL at the edge of the
statistical precipice", NeurIPS 2021, the rliable library, archived since 2025-10) and Patterson
et al. ("Empirical design in reinforcement learning", JMLR 2024) ask results to be shown, for every
method and deployment mode:

- **Scores**: a seed's score on a scenario is its mean return over the final window's evaluations
  of that scenario (the last 20% of training, :func:`~guardrl.analysis.claims.in_final_window`);
  the score matrix is seeds x scenarios, rliable's runs x tasks.
- **IQM** (the mean of the middle 50% of all scores, ``scipy.stats.trim_mean(., 0.25)``) beside the
  mean, each with a **stratified bootstrap** 95% interval: seeds resampled with replacement
  independently within each scenario (rliable's ``StratifiedBootstrap``; percentile interval).
- **Performance profiles**: the share of scores above each threshold tau, with the same bootstrap's
  pointwise 95% band.
- **The share of seeds that learn**: seeds whose final-window goal rate exceeds 0.5, with the exact
  (Clopper-Pearson) 95% interval (``scipy.stats.binomtest``).
- **The variance split**: a one-way random-effects decomposition of the final window's per-episode
  returns into the variance between seeds and the variance between episodes of one seed (ANOVA
  estimators, the between-seed component floored at 0), and the seeds' share of the total: where it
  is large, more seeds narrow an interval; where small, more evaluation episodes do.

Descriptions only: nothing here decides a verdict, and nothing here is frozen with the rules.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd
from scipy import stats

from guardrl.analysis.claims import in_final_window

__all__ = ["LEARNED_GOAL_RATE", "iqm", "learners", "markdown", "performance_profile", "profiles", "score_matrix",
           "stratified_bootstrap", "summary", "variance_split"]

#: A seed "learns" when its final-window goal rate exceeds this.
LEARNED_GOAL_RATE = 0.5


def iqm(scores: np.ndarray) -> float:
    """The interquartile mean of all ``scores`` (flattened): the mean of the middle 50%."""
    return float(stats.trim_mean(np.asarray(scores, dtype=float).ravel(), 0.25))


def _mean(scores: np.ndarray) -> float:
    return float(np.mean(scores))


def score_matrix(episodes: pd.DataFrame, total_steps: int, method: str, mode: str,
                 metric: str = "return") -> pd.DataFrame:
    """Seeds x scenarios: each seed's mean ``metric`` on each scenario over the final window."""
    part = episodes[(episodes["method"] == method) & (episodes["mode"] == mode)
                    & in_final_window(episodes["step"], total_steps)]
    if part.empty:
        raise ValueError(f"no final-window evaluations of {method!r} {mode!r} (T = {total_steps})")
    return part.astype({metric: float}).pivot_table(index="seed", columns="episode", values=metric, aggfunc="mean")


def stratified_bootstrap(matrix: np.ndarray, statistic: Callable[[np.ndarray], float | np.ndarray],
                         n_resamples: int = 2000, confidence: float = 0.95,
                         seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Percentile interval of ``statistic(matrix)``, the rows (seeds) resampled with replacement
    independently within each column (scenario), as rliable's ``StratifiedBootstrap`` does. A
    statistic may return an array (a profile): the interval is then pointwise."""
    matrix = np.asarray(matrix, dtype=float)
    n, k = matrix.shape
    if n < 2:
        shape = np.shape(statistic(matrix))
        return np.full(shape, np.nan), np.full(shape, np.nan)
    rng = np.random.default_rng(seed)
    cols = np.arange(k)
    draws = np.array([statistic(matrix[rng.integers(0, n, size=(n, k)), cols]) for _ in range(n_resamples)])
    alpha = (1 - confidence) / 2
    return np.quantile(draws, alpha, axis=0), np.quantile(draws, 1 - alpha, axis=0)


def performance_profile(matrix: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """The share of the matrix's scores above each threshold in ``taus``."""
    scores = np.asarray(matrix, dtype=float).ravel()
    return (scores[None, :] > np.asarray(taus, dtype=float)[:, None]).mean(axis=1)


def learners(goal_rates: np.ndarray, threshold: float = LEARNED_GOAL_RATE,
             confidence: float = 0.95) -> tuple[int, int, float, float]:
    """(k, n, low, high): k of n seeds whose goal rate exceeds ``threshold``, and the exact
    Clopper-Pearson interval of the share."""
    rates = np.asarray(goal_rates, dtype=float)
    n, k = len(rates), int(np.sum(rates > threshold))
    if n == 0:
        raise ValueError("no seeds")
    ci = stats.binomtest(k, n).proportion_ci(confidence, method="exact")
    return k, n, float(ci.low), float(ci.high)


def variance_split(values: np.ndarray, groups: np.ndarray) -> tuple[float, float, float]:
    """(between seeds, within a seed, seeds' share): one-way random-effects ANOVA estimators of the
    two variance components of ``values`` grouped by ``groups`` (unbalanced groups: Searle's n0);
    the between component is floored at 0. Share NaN when the total is 0."""
    values, groups = np.asarray(values, dtype=float), np.asarray(groups)
    labels, index = np.unique(groups, return_inverse=True)
    g, n = len(labels), len(values)
    if g < 2 or n <= g:
        raise ValueError(f"a variance split needs at least 2 groups and more values than groups, got {g} and {n}")
    sizes = np.bincount(index)
    means = np.bincount(index, weights=values) / sizes
    within = float(np.sum((values - means[index]) ** 2) / (n - g))
    between_ms = float(np.sum(sizes * (means - values.mean()) ** 2) / (g - 1))
    n0 = (n - np.sum(sizes**2) / n) / (g - 1)
    between = max(0.0, (between_ms - within) / n0)
    total = between + within
    return between, within, (between / total if total > 0 else float("nan"))


def summary(episodes: pd.DataFrame, total_steps: int, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """One row per (method, mode): the mean and IQM of the return scores with their stratified
    bootstrap intervals, the share of seeds that learn with its exact interval, the variance split
    (the intervals and the split NaN for one seed)."""
    rows = []
    for (method, mode), part in episodes.groupby(["method", "mode"], sort=False):
        matrix = score_matrix(part, total_steps, method, mode).to_numpy()
        goal = score_matrix(part, total_steps, method, mode, "goal_reached").mean(axis=1).to_numpy()
        window = part[in_final_window(part["step"], total_steps)]
        k, n, l_low, l_high = learners(goal)
        if n < 2:  # one seed: no spread between seeds to resample or split (a one-seed scale, issue 45)
            mean_low = iqm_low = mean_high = iqm_high = between = within = share = float("nan")
        else:
            (mean_low, iqm_low), (mean_high, iqm_high) = stratified_bootstrap(
                matrix, lambda m: np.array([_mean(m), iqm(m)]), n_resamples, seed=seed)
            between, within, share = variance_split(window["return"].to_numpy(), window["seed"].to_numpy())
        rows.append({"method": method, "mode": mode, "n_seeds": matrix.shape[0], "n_scenarios": matrix.shape[1],
                     "mean": _mean(matrix), "mean_low": mean_low, "mean_high": mean_high,
                     "iqm": iqm(matrix), "iqm_low": iqm_low, "iqm_high": iqm_high,
                     "learners": k, "learners_share": k / n, "learners_low": l_low, "learners_high": l_high,
                     "var_seeds": between, "var_episodes": within, "seed_share": share})
    return pd.DataFrame(rows)


def profiles(episodes: pd.DataFrame, total_steps: int, n_taus: int = 101, n_resamples: int = 2000,
             seed: int = 0) -> pd.DataFrame:
    """Per (method, mode, tau): the performance profile and its pointwise stratified bootstrap band,
    tau on one grid per mode from the lowest to the highest score of any method."""
    matrices = {key: score_matrix(part, total_steps, *key).to_numpy()
                for key, part in episodes.groupby(["method", "mode"], sort=False)}
    rows = []
    for mode in dict.fromkeys(m for _, m in matrices):
        scores = np.concatenate([m.ravel() for (_, md), m in matrices.items() if md == mode])
        taus = np.linspace(scores.min(), scores.max(), n_taus)
        for (method, md), matrix in matrices.items():
            if md != mode:
                continue
            low, high = stratified_bootstrap(matrix, lambda m: performance_profile(m, taus), n_resamples, seed=seed)
            rows += [{"method": method, "mode": mode, "tau": t, "share": s, "low": lo, "high": hi}
                     for t, s, lo, hi in zip(taus, performance_profile(matrix, taus), low, high)]
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The summary as a Markdown table: mean and IQM [95% stratified bootstrap], learners k/n [exact
    95%], the seeds' share of the return's variance."""
    def cell(v: float, lo: float, hi: float) -> str:
        return f"{v:.2f} [n/a]" if np.isnan(lo) else f"{v:.2f} [{lo:.2f}, {hi:.2f}]"

    out = pd.DataFrame({
        "method": table["method"], "mode": table["mode"],
        "seeds x scenarios": [f"{a} x {b}" for a, b in zip(table["n_seeds"], table["n_scenarios"])],
        "mean return": [cell(*r) for r in zip(table["mean"], table["mean_low"], table["mean_high"])],
        "IQM return": [cell(*r) for r in zip(table["iqm"], table["iqm_low"], table["iqm_high"])],
        "seeds that learn": [f"{k}/{n} [{lo:.2f}, {hi:.2f}]" for k, n, lo, hi in
                             zip(table["learners"], table["n_seeds"], table["learners_low"], table["learners_high"])],
        "seeds' share of variance": ["n/a" if np.isnan(s) else f"{s:.2f}" for s in table["seed_share"]],
    })
    return ("Beside the verdicts, not replacing them (guardrl.analysis.reporting): final window, scores per seed "
            "and scenario; intervals 95%, stratified bootstrap over seeds within scenarios; a seed learns when its "
            f"goal rate exceeds {LEARNED_GOAL_RATE}. A bootstrap interval of zero width means the seeds tied, not that "
            "the mean is known (the verdicts' rules never read one).\n\n" + out.to_markdown(index=False) + "\n")
