"""From a trials table to the report's numbers. Pure pandas, no I/O.

* :func:`seed_table`: one row per (suite, world, method, training seed) with the per-seed values
  that claims rest on: success rate, mean inverse MHD of the successful trials, and over the
  successful trials the median target clearance, the median clearance to other obstacles and
  the share of passed targets on the average human demonstration's side.
* :func:`summarize_trials`: one row per (suite, world, method). Trials of all tasks and seeds
  pooled (the paper's error bars are standard errors over trials), the clearances as median and
  interquartile range over successful trials, and every per-seed value as its mean over seeds
  with a seeded bootstrap interval over seeds. The held-out human demonstrations
  (:mod:`~bcnav_pipeline.evaluation.human_reference`) are summarised as the ``human`` row.
* per-trial Welch tests: :mod:`~bcnav_pipeline.evaluation.comparisons`; claims with the number
  of seeds they hold in: :mod:`~bcnav_pipeline.evaluation.claims`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.comparisons import compare_world
from bcnav_pipeline.evaluation.metrics import bootstrap_over_seeds, standard_error, success_rate
from bcnav_pipeline.evaluation.trials import WORLD_ROLES

GROUP_KEYS = ["suite", "world_role", "world"]
#: The per-seed values (columns of :func:`seed_table`).
SEED_VALUES = ("success", "inv_mhd", "target_clearance_m", "other_clearance_m", "same_side_share")


@dataclass(frozen=True)
class Summary:
    """``methods``: one row per (suite, world, method); ``seeds``: one row per (suite, world,
    method, seed); ``comparisons``: one row per Welch test (suite, world, family, metric,
    other)."""

    methods: pd.DataFrame
    seeds: pd.DataFrame
    comparisons: pd.DataFrame


def _finite(values: pd.Series | np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    return arr[np.isfinite(arr)]


def _mean(values: pd.Series | np.ndarray) -> float:
    arr = _finite(values)
    return float(arr.mean()) if arr.size else math.nan


def _quartiles(values: pd.Series | np.ndarray) -> tuple[float, float, float]:
    arr = _finite(values)
    if not arr.size:
        return math.nan, math.nan, math.nan
    q25, q50, q75 = np.quantile(arr, [0.25, 0.5, 0.75])
    return float(q50), float(q25), float(q75)


def _same_side_share(rows: pd.DataFrame) -> float:
    passed = int(rows["targets_passed"].sum())
    return float(rows["targets_same_side"].sum()) / passed if passed else math.nan


def seed_values(rows: pd.DataFrame) -> dict[str, float]:
    """The :data:`SEED_VALUES` of one seed's trials (module docstring)."""
    ok = rows[rows["success"]]
    return {
        "success": float(rows["success"].mean()) if len(rows) else math.nan,
        "inv_mhd": _mean(ok["inv_mhd"]),
        "target_clearance_m": _quartiles(ok["min_target_clearance_m"])[0],
        "other_clearance_m": _quartiles(ok["min_other_clearance_m"])[0],
        "same_side_share": _same_side_share(ok),
    }


def _ordered_groups(trials: pd.DataFrame) -> list[tuple[tuple, pd.DataFrame]]:
    rank = {role: i for i, role in enumerate(WORLD_ROLES)}
    return sorted(trials.groupby(GROUP_KEYS, sort=True),
                  key=lambda kv: (kv[0][0], rank.get(kv[0][1], 99), kv[0][2]))


def seed_table(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per (suite, world, method, seed) with its :data:`SEED_VALUES` and trial count."""
    rows = []
    for keys, world_group in _ordered_groups(trials):
        base = dict(zip(GROUP_KEYS, keys))
        for method in methods.ordered(set(world_group["method"])):
            of_method = world_group[world_group["method"] == method]
            for seed, g in of_method.groupby("seed", sort=True):
                rows.append({**base, "method": method, "seed": int(seed), "n_trials": len(g),
                             **seed_values(g)})
    return pd.DataFrame(rows, columns=[*GROUP_KEYS, "method", "seed", "n_trials", *SEED_VALUES])


def _method_row(group: pd.DataFrame, seeds: pd.DataFrame, *, n_resamples: int, boot_seed: int
                ) -> dict:
    rate = success_rate(group["success"].to_numpy())
    ok = group[group["success"]]
    inv = _finite(ok["inv_mhd"])
    target = _quartiles(ok["min_target_clearance_m"])
    other = _quartiles(ok["min_other_clearance_m"])
    row = {
        "n_trials": rate.n,
        "n_success": rate.successes,
        "success_rate": rate.rate,
        "success_se": rate.stderr,
        "success_wilson_low": rate.wilson_low,
        "success_wilson_high": rate.wilson_high,
        "inv_mhd_mean": float(inv.mean()) if inv.size else math.nan,
        "inv_mhd_se": standard_error(inv),
        "target_clearance_median_m": target[0],
        "target_clearance_q25_m": target[1],
        "target_clearance_q75_m": target[2],
        "other_clearance_median_m": other[0],
        "other_clearance_q25_m": other[1],
        "other_clearance_q75_m": other[2],
        "same_side_share": _same_side_share(ok),
        "collision_rate": float(group["collided"].mean()),
        "timeout_rate": float(group["timed_out"].mean()),
        "decision_steps_mean": float(group["decision_steps"].mean()),
        "path_length_m_mean": _mean(ok["path_length_m"]),
        "time_s_mean": _mean(ok["time_s"]),
        "n_seeds": len(seeds),
    }
    for value in SEED_VALUES:
        summary = bootstrap_over_seeds(seeds[value].to_numpy(), n_resamples=n_resamples,
                                       seed=boot_seed)
        row[f"{value}_seed_mean"] = summary.mean
        row[f"{value}_seed_ci_low"] = summary.ci_low
        row[f"{value}_seed_ci_high"] = summary.ci_high
    return row


def summarize_trials(
    trials: pd.DataFrame,
    human: pd.DataFrame | None = None,
    *,
    alpha: float = 0.05,
    bootstrap_samples: int = 2000,
    bootstrap_seed: int = 0,
) -> Summary:
    """Summaries, per-seed values and Welch tests of a validated trials table (see
    :func:`bcnav_pipeline.evaluation.trials.validate_trials`), with the held-out humans'
    pseudo-trials ``human`` (method ``human``) as the reference row where given."""
    table = trials if human is None or human.empty else pd.concat([trials, human],
                                                                   ignore_index=True)
    seeds = seed_table(table)
    method_rows: list[dict] = []
    comparison_rows: list[dict] = []
    for keys, world_group in _ordered_groups(table):
        base = dict(zip(GROUP_KEYS, keys))
        for method in methods.ordered(set(world_group["method"])):
            rows = world_group[world_group["method"] == method]
            of_seeds = seeds[(seeds["suite"] == base["suite"]) & (seeds["world"] == base["world"])
                             & (seeds["method"] == method)]
            method_rows.append({**base, "method": method, **_method_row(
                rows, of_seeds, n_resamples=bootstrap_samples, boot_seed=bootstrap_seed)})
        comparison_rows += [{**base, **c} for c in compare_world(world_group, alpha=alpha)]
    return Summary(methods=pd.DataFrame(method_rows), seeds=seeds,
                   comparisons=pd.DataFrame(comparison_rows))


def per_task_table(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per (suite, world, task, method): trials, success rate, and over the successful
    trials the mean inverse MHD, the median target and other clearances and the same-side
    share; collision rate and mean decision steps over all trials."""
    rows = []
    for (suite, world, task, method), g in trials.groupby(
            ["suite", "world", "task_id", "method"], sort=True):
        ok = g[g["success"]]
        rows.append({"suite": suite, "world": world, "task_id": task, "method": method,
                     "n_trials": len(g), "success_rate": float(g["success"].mean()),
                     "inv_mhd_mean": _mean(ok["inv_mhd"]),
                     "target_clearance_median_m": _quartiles(ok["min_target_clearance_m"])[0],
                     "other_clearance_median_m": _quartiles(ok["min_other_clearance_m"])[0],
                     "same_side_share": _same_side_share(ok),
                     "collision_rate": float(g["collided"].mean()),
                     "decision_steps_mean": float(g["decision_steps"].mean())})
    return pd.DataFrame(rows)
