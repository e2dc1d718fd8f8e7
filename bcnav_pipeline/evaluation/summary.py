"""From a trials table to the numbers of Fig. 4 and the report's tables. Pure pandas, no I/O.

Per world and method, trials of all tasks and seeds are pooled (the paper's error bars are the
standard error over trials). With several training seeds, the per-seed values are also given
as a mean and a seeded bootstrap interval over seeds. Significance: Welch t-tests of ``bc``
against each method of a *family*, Bonferroni-corrected within the family: the baselines
(``bojarski``, ``pfeiffer``: alpha / 2, the paper's 0.025) form the primary family that Fig. 4
marks; the extra rows form a second, exploratory family.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from bcnav_pipeline.evaluation import methods as Mth
from bcnav_pipeline.evaluation.metrics import (
    bootstrap_over_seeds,
    compare_against_reference,
    standard_error,
    success_rate,
)
from bcnav_pipeline.evaluation.trials import WORLD_ROLES

GROUP_KEYS = ["suite", "world_role", "world"]
METRICS = ("success", "inv_mhd")


@dataclass(frozen=True)
class Summary:
    """``methods``: one row per (suite, world, method); ``comparisons``: one row per Welch
    test (suite, world, metric, family, other)."""

    methods: pd.DataFrame
    comparisons: pd.DataFrame


def _finite_mean(values: pd.Series) -> float:
    arr = np.asarray(values, dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    return float(arr.mean()) if arr.size else math.nan


def _method_row(group: pd.DataFrame, *, n_resamples: int, boot_seed: int) -> dict:
    rate = success_rate(group["success"].to_numpy())
    inv = group.loc[group["success"], "inv_mhd"].to_numpy(dtype=np.float64)
    inv = inv[~np.isnan(inv)]
    seeds = sorted(group["seed"].unique())
    seed_groups = [group[group["seed"] == s] for s in seeds]
    seed_success = bootstrap_over_seeds([g["success"].mean() for g in seed_groups],
                                        n_resamples=n_resamples, seed=boot_seed)
    seed_inv = bootstrap_over_seeds([_finite_mean(g.loc[g["success"], "inv_mhd"])
                                     for g in seed_groups],
                                    n_resamples=n_resamples, seed=boot_seed)
    return {
        "n_trials": rate.n,
        "n_success": rate.successes,
        "success_rate": rate.rate,
        "success_se": rate.stderr,
        "success_wilson_low": rate.wilson_low,
        "success_wilson_high": rate.wilson_high,
        "inv_mhd_mean": float(inv.mean()) if inv.size else math.nan,
        "inv_mhd_se": standard_error(inv),
        "collision_rate": float(group["collided"].mean()),
        "timeout_rate": float(group["timed_out"].mean()),
        "decision_steps_mean": float(group["decision_steps"].mean()),
        "path_length_m_mean": _finite_mean(group.loc[group["success"], "path_length_m"]),
        "time_s_mean": _finite_mean(group.loc[group["success"], "time_s"]),
        "min_target_clearance_m_mean": _finite_mean(group["min_target_clearance_m"]),
        "n_seeds": int(group["seed"].nunique()),
        "success_seed_mean": seed_success.mean,
        "success_seed_ci_low": seed_success.ci_low,
        "success_seed_ci_high": seed_success.ci_high,
        "inv_mhd_seed_mean": seed_inv.mean,
        "inv_mhd_seed_ci_low": seed_inv.ci_low,
        "inv_mhd_seed_ci_high": seed_inv.ci_high,
    }


def _metric_values(group: pd.DataFrame, method: str, metric: str) -> np.ndarray:
    rows = group[group["method"] == method]
    if metric == "success":
        return rows["success"].to_numpy(dtype=np.float64)
    return rows.loc[rows["success"], "inv_mhd"].to_numpy(dtype=np.float64)


def summarize_trials(
    trials: pd.DataFrame,
    *,
    alpha: float = 0.05,
    reference: str = Mth.PROPOSED,
    baselines: tuple[str, ...] = Mth.BASELINES,
    bootstrap_samples: int = 2000,
    bootstrap_seed: int = 0,
) -> Summary:
    """Summaries and Welch tests of a validated trials table (see
    :func:`bcnav_pipeline.evaluation.trials.validate_trials`)."""
    method_rows: list[dict] = []
    comparison_rows: list[dict] = []
    role_rank = {role: i for i, role in enumerate(WORLD_ROLES)}
    groups = sorted(trials.groupby(GROUP_KEYS, sort=True),
                    key=lambda kv: (kv[0][0], role_rank.get(kv[0][1], 99), kv[0][2]))
    for keys, world_group in groups:
        base = dict(zip(GROUP_KEYS, keys))
        present = Mth.ordered(set(world_group["method"]))
        for method in present:
            rows = world_group[world_group["method"] == method]
            method_rows.append({**base, "method": method, **_method_row(
                rows, n_resamples=bootstrap_samples, boot_seed=bootstrap_seed)})
        if reference not in present:
            continue
        families = {
            "baselines": [m for m in present if m in baselines],
            "extra": [m for m in present if m != reference and m not in baselines],
        }
        for metric in METRICS:
            ref_values = _metric_values(world_group, reference, metric)
            for family, others in families.items():
                tests = compare_against_reference(
                    ref_values,
                    {m: _metric_values(world_group, m, metric) for m in others},
                    metric=metric,
                    reference=reference,
                    alpha=alpha,
                )
                comparison_rows += [{**base, "family": family, **asdict(t)} for t in tests]
    methods_df = pd.DataFrame(method_rows)
    comparisons_df = pd.DataFrame(comparison_rows)
    return Summary(methods=methods_df, comparisons=comparisons_df)


def per_task_table(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per (suite, world, task, method): trials, success rate, mean inverse MHD of the
    successful trials, collision rate, mean decision steps."""
    rows = []
    for (suite, world, task, method), g in trials.groupby(
            ["suite", "world", "task_id", "method"], sort=True):
        inv = g.loc[g["success"], "inv_mhd"].to_numpy(dtype=np.float64)
        inv = inv[~np.isnan(inv)]
        rows.append({"suite": suite, "world": world, "task_id": task, "method": method,
                     "n_trials": len(g), "success_rate": float(g["success"].mean()),
                     "inv_mhd_mean": float(inv.mean()) if inv.size else math.nan,
                     "collision_rate": float(g["collided"].mean()),
                     "decision_steps_mean": float(g["decision_steps"].mean())})
    return pd.DataFrame(rows)


def significance_marks(summary: Summary) -> dict[tuple[str, str, str], bool]:
    """(world, metric, other method) -> significant, for the primary (baseline) family."""
    comp = summary.comparisons
    if comp.empty:
        return {}
    primary = comp[comp["family"] == "baselines"]
    return {(r.world, r.metric, r.other): bool(r.significant) for r in primary.itertuples()}
