"""The data-efficiency study's part of the report: bc against the number of human demos.

Pure: the study's trials by count in, per-world rows, a figure and ``metrics.json`` entries out.
Every value is a mean over training seeds with its percentile-bootstrap interval over seeds,
from :func:`~bcnav_pipeline.evaluation.summary.summarize_trials` (the headline's computation),
run once per count. The reference lines (bc without fine-tuning, the held-out humans) are the
main run's rows: neither depends on the number of human demonstrations.

:func:`load_study` reads the study's table (kept out of :mod:`~bcnav_pipeline.report.loaders`,
which ``evaluate`` imports: a change here must not make the evaluation stale).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.summary import Summary, summarize_trials
from bcnav_pipeline.evaluation.trials import WORLD_ROLES, validate_trials
from bcnav_pipeline.report import figures

#: The data-efficiency study's bc trials, every count (written by ``bcnav study demos``).
STUDY_TRIALS = "stages/study/demos/trials.parquet"
#: Its column with the number of human demonstrations per task.
STUDY_COUNT_COLUMN = "human_demos"


def load_study(path: Path) -> dict[int, pd.DataFrame]:
    """The study's trials table split by its ``human_demos`` count, each part validated;
    ValueError naming the file on a bad table."""
    try:
        df = pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the study's trials table: {exc}") from None
    if STUDY_COUNT_COLUMN not in df.columns:
        raise ValueError(f"{path}: missing column {STUDY_COUNT_COLUMN!r}")
    return {int(k): validate_trials(g.drop(columns=[STUDY_COUNT_COLUMN]), source=f"{path} ({k} demos)")
            for k, g in df.groupby(STUDY_COUNT_COLUMN, sort=True)}


#: The values the study shows, in panel order (per-seed values of the summary).
STUDY_VALUES = ("target_clearance_m", "inv_mhd", "success")
REFERENCES = (methods.BC_PRETRAIN_ONLY, methods.HUMAN)


def _triple(row: pd.Series, value: str) -> tuple[float, float, float]:
    return (float(row[f"{value}_seed_mean"]), float(row[f"{value}_seed_ci_low"]),
            float(row[f"{value}_seed_ci_high"]))


def study_worlds(study: dict[int, pd.DataFrame], summary: Summary, params: ReportParams
                 ) -> list[dict[str, Any]]:
    """One entry per (suite, world): ``rows`` (one per count: count, n_seeds, n_trials and a
    (mean, ci_low, ci_high) triple per :data:`STUDY_VALUES`) and ``refs`` (reference row ->
    value -> triple, from the main run's ``summary``)."""
    per_count = {}
    for count, trials in sorted(study.items()):
        bc = trials[trials["method"] == methods.PROPOSED]
        if bc.empty:
            continue
        per_count[count] = summarize_trials(bc, alpha=params.alpha,
                                            bootstrap_samples=params.bootstrap_samples,
                                            bootstrap_seed=0).methods
    keys = {(r.suite, r.world_role, r.world) for frame in per_count.values() for r in frame.itertuples()}
    rank = {role: i for i, role in enumerate(WORLD_ROLES)}
    out = []
    for suite, role, world in sorted(keys, key=lambda k: (k[0], rank.get(k[1], 99), k[2])):
        rows = []
        for count, frame in per_count.items():
            r = frame[(frame["suite"] == suite) & (frame["world"] == world)]
            if r.empty:
                continue
            r = r.iloc[0]
            rows.append({"count": count, "n_seeds": int(r["n_seeds"]), "n_trials": int(r["n_trials"]),
                         **{v: _triple(r, v) for v in STUDY_VALUES}})
        refs = {}
        main = summary.methods
        for method in REFERENCES:
            r = main[(main["suite"] == suite) & (main["world"] == world) & (main["method"] == method)] \
                if not main.empty else main
            if not r.empty:
                refs[method] = {v: _triple(r.iloc[0], v) for v in STUDY_VALUES}
        out.append({"suite": suite, "role": role, "world": world, "rows": rows, "refs": refs})
    return out


def study_metrics(worlds: list[dict[str, Any]]) -> dict[str, Any]:
    """``metrics.json``'s ``study``: suite.world.<count>.value (seed means)."""
    out: dict[str, Any] = {}
    for w in worlds:
        node = out.setdefault(w["suite"], {}).setdefault(w["world"], {})
        for r in w["rows"]:
            node[str(r["count"])] = {v: (r[v][0] if math.isfinite(r[v][0]) else None)
                                     for v in STUDY_VALUES}
    return out


def study_svg(world: dict[str, Any]) -> str:
    """Target clearance, MHD⁻¹ and success of bc against the number of human demos (error
    bars: bootstrap interval over seeds), with the reference rows as horizontal lines."""
    return figures.study_svg(world["rows"], world["refs"], STUDY_VALUES,
                             f"{world['world']} ({world['suite']}, {world['role']} world)")
