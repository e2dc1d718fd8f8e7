"""Build the report from in-memory inputs: summaries, figures, ``metrics.json`` content and the
HTML page. No file I/O here (:mod:`bcnav_pipeline.report.loaders` reads the inputs, the
``report`` stage writes the outputs).

Example (a preview on synthetic data)::

    from eval_factories import synthetic_trials  # tests/eval_factories.py
    trials, worlds, demos = synthetic_trials()
    inputs = ReportInputs(trials=trials, worlds={n: w for n, w in worlds.values()},
                          human_demos=demos)
    artifacts = build_report(inputs)
    artifacts.html  # one self-contained page
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.claims import check_claims
from bcnav_pipeline.evaluation.human_reference import human_trials
from bcnav_pipeline.evaluation.metrics import average_demonstration
from bcnav_pipeline.evaluation.summary import (
    SEED_VALUES,
    Summary,
    per_task_table,
    summarize_trials,
)
from bcnav_pipeline.evaluation.trials import trajectory_xy
from bcnav_pipeline.report import figures
from bcnav_pipeline.report.study import study_metrics, study_svg, study_worlds
from bcnav_pipeline.report.html import render_page
from bcnav_pipeline.worlds import World

#: The robot width the passing-side groups use when the params do not say [m].
DEFAULT_ROBOT_WIDTH_M = 0.67


@dataclass
class ReportInputs:
    """Everything the report shows.

    Attributes:
        trials: a validated trials table (all suites), see
            :mod:`bcnav_pipeline.evaluation.trials`.
        worlds: world name -> World, for every world in ``trials``.
        human_demos: (world, task_id) -> held-out human demonstrations, each (T, 2) [m].
        params: the params the results depend on, as plain data (``config.result_params``).
        protocol: evaluation protocol facts shown in the report (success radius, decision
            budget, the baselines' simulated-time budget, trials per task, seeds).
        datasets: one dict per dataset (suite, name, episodes, frames, fps, ...).
        stage_runs: stage name -> contents of ``stages/<stage>/run.json``.
        provenance: git SHA, package versions, python, platform.
        study: the data-efficiency study's trials by number of human demos per task (``bcnav
            study demos``); None when the study has not been run.
    """

    trials: pd.DataFrame
    worlds: dict[str, World]
    human_demos: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    protocol: dict[str, Any] = field(default_factory=dict)
    datasets: list[dict[str, Any]] = field(default_factory=list)
    stage_runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    study: dict[int, pd.DataFrame] | None = None

    @property
    def robot_width_m(self) -> float:
        return float(self.params.get("sim", {}).get("robot", {}).get("width_m",
                                                                      DEFAULT_ROBOT_WIDTH_M))


@dataclass
class WorldSection:
    """One world's part of the page."""

    suite: str
    role: str
    world: str
    fig4_svg: str
    fig3_png: bytes
    rows: pd.DataFrame

    @property
    def fig3_data_uri(self) -> str:
        return "data:image/png;base64," + base64.b64encode(self.fig3_png).decode("ascii")


@dataclass
class ReportArtifacts:
    """``html``: the page; ``metrics``: the ``metrics.json`` content; ``figures``: file name
    (under ``reports/figures/``) -> bytes."""

    html: str
    metrics: dict[str, Any]
    figures: dict[str, bytes]
    summary: Summary
    claims: pd.DataFrame


def _clean(value: Any) -> Any:
    """JSON-safe scalars: NaN/inf -> None, numpy -> Python, floats to 12 significant digits."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return float(f"{v:.12g}") if math.isfinite(v) else None
    return value


def metrics_dict(summary: Summary, claims: pd.DataFrame, per_task: pd.DataFrame
                 ) -> dict[str, Any]:
    """``metrics.json``: ``headline`` (seed means: suite.world.row.value), ``rows`` (every
    summary figure: suite.world.row.figure), ``tests`` (suite.world.family.metric.other:
    p, alpha, significant, direction), ``claims`` (suite.world.claim: holds, n_seeds) and
    ``tasks`` (suite.world.task.row: per-task figures), nested so that ``dvc metrics show``
    lists dotted names."""
    out: dict[str, Any] = {"headline": {}, "rows": {}, "tests": {}, "claims": {}, "tasks": {}}
    skip = {"suite", "world", "world_role", "method"}
    for row in summary.methods.to_dict("records"):
        where = (row["suite"], row["world"], row["method"])
        headline = {v: _clean(row[f"{v}_seed_mean"]) for v in SEED_VALUES}
        out["headline"].setdefault(where[0], {}).setdefault(where[1], {})[where[2]] = headline
        out["rows"].setdefault(where[0], {}).setdefault(where[1], {})[where[2]] = {
            k: _clean(v) for k, v in row.items() if k not in skip}
    for row in summary.comparisons.to_dict("records"):
        node = out["tests"].setdefault(row["suite"], {}).setdefault(row["world"], {})
        node.setdefault(row["family"], {}).setdefault(row["metric"], {})[row["other"]] = {
            "p_value": _clean(row["p_value"]), "alpha": _clean(row["alpha_corrected"]),
            "significant": bool(row["significant"]), "direction": int(row["direction"]),
            "mean_bc": _clean(row["mean_reference"]), "mean_other": _clean(row["mean_other"])}
    for row in claims.to_dict("records"):
        node = out["claims"].setdefault(row["suite"], {}).setdefault(row["world"], {})
        node[row["claim"]] = {"holds": int(row["holds"]), "n_seeds": int(row["n_seeds"])}
    for row in per_task.to_dict("records"):
        node = out["tasks"].setdefault(row["suite"], {}).setdefault(row["world"], {})
        node.setdefault(row["task_id"], {})[row["method"]] = {
            k: _clean(v) for k, v in row.items() if k not in {*skip, "task_id"}}
    return out


def sample_rollouts(trials: pd.DataFrame, per_method_task: int
                    ) -> dict[str, list[tuple[np.ndarray, bool]]]:
    """Per method, up to ``per_method_task`` trajectories of each task, successful trials
    first (in seed, trial order), as ``(xy (T, 2), success)``."""
    out: dict[str, list[tuple[np.ndarray, bool]]] = {}
    if per_method_task <= 0:
        return out
    for method in methods.ordered(set(trials["method"]) - {methods.HUMAN}):
        rows = trials[trials["method"] == method].assign(_fail=lambda d: ~d["success"])
        rows = rows.sort_values(["task_id", "_fail", "seed", "trial"], kind="stable")
        picked = rows.groupby("task_id", sort=True).head(per_method_task)
        out[method] = [(trajectory_xy(r), bool(r["success"])) for _, r in picked.iterrows()
                       if len(r["traj_x_m"]) >= 2]
    return out


def _marks(comparisons: pd.DataFrame, suite: str, world: str) -> dict[tuple[str, str], str]:
    if comparisons.empty:
        return {}
    of_world = comparisons[(comparisons["suite"] == suite) & (comparisons["world"] == world)
                           & comparisons["family"].isin(["baselines", "clearance"])]
    return {(r.metric, r.other): figures.significance_mark(bool(r.significant), int(r.direction))
            for r in of_world.itertuples()}


def _world_section(suite: str, role: str, world_name: str, inputs: ReportInputs,
                   summary: Summary, params: ReportParams, n_points: int) -> WorldSection:
    rows = summary.methods[(summary.methods["suite"] == suite)
                           & (summary.methods["world"] == world_name)]
    fig4 = figures.fig4_svg(rows, _marks(summary.comparisons, suite, world_name),
                            f"{world_name} ({suite}, {role} world)")
    world = inputs.worlds[world_name]
    demos = {task: d for (w, task), d in sorted(inputs.human_demos.items()) if w == world_name}
    averages = {task: average_demonstration(d, n_points) for task, d in demos.items() if d}
    world_trials = inputs.trials[(inputs.trials["suite"] == suite)
                                 & (inputs.trials["world"] == world_name)]
    fig3 = figures.world_map_png(
        world, demos=demos, average_demos=averages,
        rollouts=sample_rollouts(world_trials, params.rollouts_per_method_in_map),
        title=f"{world_name}: human demonstrations and sample rollouts",
    )
    return WorldSection(suite=suite, role=role, world=world_name, fig4_svg=fig4, fig3_png=fig3,
                        rows=rows)


def build_report(inputs: ReportInputs, params: ReportParams | None = None,
                 n_points: int = 200) -> ReportArtifacts:
    """Summaries, claims, figures, metrics and the HTML page. ``n_points``: arc-length
    resampling of the average human demonstrations (as in the evaluation)."""
    params = params or ReportParams()
    keys = (inputs.trials[["suite", "world_role", "world"]].drop_duplicates()
            .sort_values(["suite", "world_role"], key=lambda s: s.map(
                {"train": 0, "test": 1}) if s.name == "world_role" else s))
    roles = {r.world: (r.suite, r.world_role) for r in keys.itertuples()}
    human = human_trials(inputs.human_demos, inputs.worlds, roles, n_points=n_points,
                         robot_width_m=inputs.robot_width_m)
    summary = summarize_trials(inputs.trials, human, alpha=params.alpha,
                               bootstrap_samples=params.bootstrap_samples, bootstrap_seed=0)
    claims = check_claims(summary.seeds)
    everything = pd.concat([inputs.trials, human], ignore_index=True) if not human.empty \
        else inputs.trials
    sections = [_world_section(r.suite, r.world_role, r.world, inputs, summary, params, n_points)
                for r in keys.itertuples()]
    figs: dict[str, bytes] = {}
    for s in sections:
        figs[f"{s.suite}_{s.world}_fig4.svg"] = s.fig4_svg.encode("utf-8")
        figs[f"{s.suite}_{s.world}_fig3.png"] = s.fig3_png
    study = study_worlds(inputs.study, summary, params) if inputs.study else []
    for w in study:
        w["svg"] = study_svg(w)
        figs[f"{w['suite']}_{w['world']}_study_demos.svg"] = w["svg"].encode("utf-8")
    html = render_page(inputs=inputs, summary=summary, claims=claims, trials=everything,
                       sections=sections, alpha=params.alpha,
                       rollouts_per_method=params.rollouts_per_method_in_map,
                       study=study, study_counts=_study_counts(inputs.params))
    metrics = metrics_dict(summary, claims, per_task_table(everything))
    if study:
        metrics["study"] = study_metrics(study)
    return ReportArtifacts(html=html, metrics=metrics, figures=figs, summary=summary, claims=claims)


def _study_counts(params: dict[str, Any]) -> list[int]:
    """The counts ``bcnav study demos`` would run with these params (empty: unknown)."""
    counts = params.get("study", {}).get("demo_counts") or []
    main = params.get("ingest", {}).get("demos_per_task")
    return sorted({*counts, *([main] if main else [])})
