"""The variant tables derived from the per-seed tables, one function each: the workflow's rules
write them (``workflow/scripts/aggregate_eval.py``, ``aggregate_values.py``, ``claims.py``) and
publishing re-derives them to check what it publishes (``scripts/publish_variant.py``).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from guardrl.analysis.aggregate import final_summary, method_summary, run_means, value_means
from guardrl.analysis.claims import claims, rule_samples
from guardrl.evaluate import read_episodes

__all__ = ["claims_table", "eval_tables", "first_difference", "value_table"]

def eval_tables(paths: Sequence[str | Path]) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(per-run means, per-method summary, final summary) of the evaluation tables at ``paths``."""
    runs = run_means(read_episodes(list(paths)))
    summary = method_summary(runs)
    return runs, summary, final_summary(summary)


def value_table(paths: Sequence[str | Path]) -> pd.DataFrame:
    """One method's critic grids (the value tables at ``paths``) averaged over seeds."""
    return value_means(pd.concat([pd.read_csv(p) for p in paths], ignore_index=True))


def claims_table(episodes: Sequence[str | Path], values: Sequence[str | Path], traj: str | Path,
                 total_steps: int) -> tuple[pd.DataFrame, dict[str, Any]]:
    """(the claims table, the rules' samples) from the evaluation tables, Decay's and Filter's value
    tables (may be none) and the w/o CBF trajectory table, for a run of ``total_steps``."""
    tables = (read_episodes(list(episodes)),
              pd.concat([pd.read_csv(p) for p in values], ignore_index=True) if values else None,
              pd.read_csv(traj))
    samples = rule_samples(*tables, total_steps)  # the configured seeds only: the rule's inputs
    return claims(*tables, total_steps, samples=samples), samples


def first_difference(written: str | Path, derived: pd.DataFrame, rtol: float = 1e-9) -> str | None:
    """None if the CSV at ``written`` holds ``derived`` (numbers within ``rtol``, as CSV round-trips
    them); else the first difference: a column, a row count, or a cell with both values."""
    mine = pd.read_csv(written)
    want = pd.read_csv(io.StringIO(derived.to_csv(index=False)))
    if list(mine.columns) != list(want.columns):
        return f"its columns are {list(mine.columns)}, its inputs give {list(want.columns)}"
    if len(mine) != len(want):
        return f"it has {len(mine)} rows, its inputs give {len(want)}"
    for col in want.columns:
        a, b = mine[col], want[col]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            x, y = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
            same = np.isclose(x, y, rtol=rtol, atol=0.0, equal_nan=True)
        else:
            same = ((a.isna() & b.isna()) | (a.astype(str) == b.astype(str))).to_numpy()
        if not same.all():
            row = int(np.flatnonzero(~same)[0])
            return f"row {row + 2}, column {col!r} holds {a.iloc[row]!r}, its inputs give {b.iloc[row]!r}"
    return None
