"""Per-trial Welch tests of the proposed method against the other rows of one world, in
families, Bonferroni-corrected within each family (alpha / number of methods in it):

* ``baselines``: bc against Bojarski and Pfeiffer on success and inverse MHD (the paper's
  Fig. 4 tests, alpha / 2 = 0.025);
* ``clearance``: bc against bc without fine-tuning and against the planner on the target
  clearance of successful trials (does fine-tuning widen the berth?);
* ``extra``: bc against the remaining rows on success and inverse MHD (exploratory).

Every test keeps its direction (:attr:`~bcnav_pipeline.evaluation.metrics.Comparison.direction`:
+1 when bc's mean is the larger), so a row that beats bc is never shown as bc's win. These are
per-trial tests: trials of one training seed are not independent draws of the training, so
claims rest on the per-seed values (:mod:`~bcnav_pipeline.evaluation.claims`). The reference
rows (:data:`~bcnav_pipeline.evaluation.methods.UNTESTED`) are never tested. Pure pandas, no I/O.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pandas as pd

from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.metrics import compare_against_reference

#: family -> (metrics, the methods it compares bc with; None: every row but bc and the baselines)
FAMILIES: dict[str, tuple[tuple[str, ...], tuple[str, ...] | None]] = {
    "baselines": (("success", "inv_mhd"), methods.BASELINES),
    "clearance": (("target_clearance",), (methods.BC_PRETRAIN_ONLY, methods.PLANNER)),
    "extra": (("success", "inv_mhd"), None),
}
#: What a higher value means, per metric (for the report's wording).
HIGHER_MEANS = {"success": "more successes", "inv_mhd": "more human-like",
                "target_clearance": "wider berth"}


def trial_values(rows: pd.DataFrame, metric: str) -> np.ndarray:
    """The per-trial sample a metric is tested on: success of every trial, inverse MHD and
    target clearance of the successful ones."""
    if metric == "success":
        return rows["success"].to_numpy(dtype=np.float64)
    column = {"inv_mhd": "inv_mhd", "target_clearance": "min_target_clearance_m"}[metric]
    values = rows.loc[rows["success"], column].to_numpy(dtype=np.float64)
    return values[np.isfinite(values)]


def compare_world(world_trials: pd.DataFrame, *, alpha: float = 0.05,
                  reference: str = methods.PROPOSED) -> list[dict]:
    """The tests (module docstring) of one world's trials, one dict per test."""
    present = set(world_trials["method"]) - methods.UNTESTED
    if reference not in present:
        return []
    out: list[dict] = []
    for family, (metrics, members) in FAMILIES.items():
        pool = members if members is not None else tuple(
            m for m in methods.ordered(present) if m not in methods.BASELINES)
        others = [m for m in pool if m in present and m != reference]
        if not others:
            continue
        for metric in metrics:
            ref = trial_values(world_trials[world_trials["method"] == reference], metric)
            tests = compare_against_reference(
                ref, {m: trial_values(world_trials[world_trials["method"] == m], metric)
                      for m in others},
                metric=metric, reference=reference, alpha=alpha)
            out += [{"family": family, **asdict(t), "direction": t.direction} for t in tests]
    return out
