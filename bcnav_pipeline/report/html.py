"""The report page: one self-contained HTML file (inline CSS, inline SVG, base64 PNG; no
scripts, no external resources), rendered from the jinja2 template
``templates/report.html.jinja``. This module turns the summaries into the template's rows and
holds the number formats; no I/O beyond reading the package's own templates.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import jinja2
import pandas as pd
import yaml
from markupsafe import Markup

from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.comparisons import HIGHER_MEANS
from bcnav_pipeline.evaluation.summary import SEED_VALUES, Summary, per_task_table

if TYPE_CHECKING:
    from bcnav_pipeline.report.build import ReportInputs, WorldSection

DASH = Markup("&ndash;")
HEADLINE_ROWS = (methods.PROPOSED, *methods.BASELINES, methods.PLANNER, methods.BC_PRETRAIN_ONLY,
                 methods.BC_SEPARATE, methods.HUMAN_ROUTE, methods.HUMAN)
#: The protocol facts the page states (a missing one shows as a dash).
PROTOCOL_KEYS = ("success_radius_m", "max_decisions", "decision_time_s", "baseline_time_budget_s",
                 "trials_per_task", "training_seeds", "evaluation_seed", "finetune_mirror",
                 "segment_all_phases", "augment_lateral_shift_m")
METRIC_NAMES = {"success": "success", "inv_mhd": "MHD⁻¹", "target_clearance": "target clearance"}


def fmt(value: Any, digits: int = 3) -> str | Markup:
    """A number for a table cell (a dash for missing or NaN)."""
    if value is None:
        return DASH
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return DASH
    if math.isinf(v):
        return Markup("&infin;") if v > 0 else Markup("&minus;&infin;")
    return f"{v:.{digits}f}"


def fmt_p(p: Any) -> str | Markup:
    """A p-value: 3 significant digits, '< 1e-6' below that."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return DASH
    return "< 1e-6" if float(p) < 1e-6 else f"{float(p):.3g}"


def pm(value: Any, err: Any, digits: int = 3) -> str | Markup:
    """``value ± err``; a dash when the value is missing."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return DASH
    return Markup(f"{fmt(value, digits)} &plusmn; {fmt(err, digits)}")


def iqr(median: Any, q25: Any, q75: Any, digits: int = 2) -> str | Markup:
    """``median [q25, q75]``."""
    if median is None or (isinstance(median, float) and math.isnan(median)):
        return DASH
    return Markup(f"{fmt(median, digits)} [{fmt(q25, digits)}, {fmt(q75, digits)}]")


def ci(triple: tuple[Any, Any, Any], digits: int = 3) -> str | Markup:
    """``mean [low, high]`` of a (mean, low, high) triple."""
    mean, low, high = triple
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return DASH
    return Markup(f"{fmt(mean, digits)} <small>[{fmt(low, digits)}, {fmt(high, digits)}]</small>")


def cell(value: Any) -> str | Markup:
    """Text as is, whole numbers without decimals, other numbers with 3."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    return fmt(value, 0 if float(value).is_integer() else 3)


@functools.cache
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("bcnav_pipeline.report", "templates"),
        autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=False,
        keep_trailing_newline=True,
    )
    env.filters.update(fmt=fmt, fmt_p=fmt_p, pm=pm, iqr=iqr, ci=ci, cell=cell)
    return env


def _css(row_method: str) -> str:
    if row_method in methods.UNTESTED:
        return "reference"
    return "extra" if row_method in methods.EXTRA_ROWS else ""


def _headline(summary: Summary) -> list[dict[str, Any]]:
    out = []
    for (suite, role, world), g in summary.methods.groupby(["suite", "world_role", "world"],
                                                           sort=False):
        rows = []
        for m in HEADLINE_ROWS:
            r = g[g["method"] == m]
            if r.empty:
                continue
            r = r.iloc[0]
            rows.append({"name": methods.display_name(m), "css": _css(m), "n_seeds": r["n_seeds"],
                         **{v: (r[f"{v}_seed_mean"], r[f"{v}_seed_ci_low"],
                                r[f"{v}_seed_ci_high"]) for v in SEED_VALUES}})
        out.append({"suite": suite, "role": role, "world": world, "rows": rows})
    return out


def _claims(claims: pd.DataFrame) -> dict[str, Any]:
    worlds = list(dict.fromkeys(claims["world"])) if not claims.empty else []
    rows = []
    for key, g in claims.groupby("claim", sort=False):
        by_world = {r.world: r for r in g.itertuples()}
        cells = []
        for w in worlds:
            r = by_world.get(w)
            if r is None:
                cells.append({"text": DASH, "css": ""})
                continue
            css = "all" if r.holds == r.n_seeds else ("none" if r.holds == 0 else "some")
            cells.append({"text": f"{r.holds}/{r.n_seeds}", "css": css})
        rows.append({"key": key, "text": g["text"].iloc[0], "cells": cells})
    return {"worlds": worlds, "rows": rows}


def _tests(comparisons: pd.DataFrame) -> list[dict[str, Any]]:
    rows = []
    for r in comparisons.to_dict("records"):
        higher = HIGHER_MEANS.get(r["metric"], "higher")
        if r["significant"] and r["direction"] > 0:
            result, css = f"▲ bc higher ({higher})", "up"
        elif r["significant"] and r["direction"] < 0:
            result, css = f"▼ bc lower ({methods.display_name(r['other'])}: {higher})", "down"
        else:
            result, css = "not significant", ""
        rows.append({**r, "metric_name": METRIC_NAMES.get(r["metric"], r["metric"]),
                     "other_name": methods.display_name(r["other"]), "result": result,
                     "css": css})
    return rows


def _task_table(trials: pd.DataFrame, world: str) -> tuple[list[str], list[dict[str, Any]]]:
    table = per_task_table(trials[trials["world"] == world])
    if table.empty:
        return [], []
    present = methods.ordered(set(table["method"]))
    rows = []
    for task, g in table.groupby("task_id", sort=True):
        cells = []
        for m in present:
            r = g[g["method"] == m]
            if r.empty:
                cells.append(DASH)
                continue
            r = r.iloc[0]
            cells.append(Markup(" / ").join([fmt(r["success_rate"], 2), fmt(r["inv_mhd_mean"], 2),
                                             fmt(r["target_clearance_median_m"], 2),
                                             fmt(r["same_side_share"], 2)]))
        rows.append({"task": task, "cells": cells})
    return [methods.display_name(m) for m in present], rows


def _stage_rows(stage_runs: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for name, run in stage_runs.items():
        seeds = run.get("seeds")
        rows.append({"stage": name, "wall": run.get("duration_s"),
                     "sha": str(run.get("git_sha") or "")[:12], "status": str(run.get("status", "")),
                     "started": str(run.get("started_at", ""))[:19],
                     "seeds": json.dumps(seeds, sort_keys=True) if seeds else ""})
    return rows


def render_page(*, inputs: ReportInputs, summary: Summary, claims: pd.DataFrame,
                trials: pd.DataFrame, sections: Sequence[WorldSection], alpha: float,
                rollouts_per_method: int, extra_sections: Sequence[dict[str, str]] = (),
                study: Sequence[dict[str, Any]] = (), study_counts: Sequence[int] = ()) -> str:
    """The whole page as a string. ``trials``: the trials table with the humans' pseudo-trials;
    ``extra_sections``: further ``{"anchor", "title", "html"}`` sections (trusted HTML);
    ``study``: the data-efficiency study's worlds (:func:`bcnav_pipeline.report.study.study_worlds`
    with their ``svg``), empty when it has not been run; ``study_counts``: the counts it runs."""
    prov = inputs.provenance
    proto = {key: None for key in PROTOCOL_KEYS} | dict(inputs.protocol)
    proto["training_seeds"] = proto["training_seeds"] or sorted({int(s) for s in inputs.trials["seed"]})
    seeds = {"evaluation seed (trial k: start jitter and sensor noise)": proto.get("evaluation_seed"),
             "bootstrap seed": 0}
    provenance_rows = [(k, v) for k, v in prov.items() if k != "packages"]
    provenance_rows += [(k, v) for k, v in seeds.items() if v is not None]
    world_sections = []
    for s in sections:
        columns, task_rows = _task_table(trials, s.world)
        seed_rows = []
        if int(s.rows["n_seeds"].max() if not s.rows.empty else 0) > 1:
            of_world = summary.seeds[summary.seeds["world"] == s.world]
            seed_rows = [{**r, "name": methods.display_name(r["method"])}
                         for r in of_world.to_dict("records")]
        world_sections.append({
            "suite": s.suite, "role": s.role, "world": s.world, "fig4_svg": Markup(s.fig4_svg),
            "fig3_uri": s.fig3_data_uri, "task_columns": columns, "task_rows": task_rows,
            "rows": [{**r, "name": methods.display_name(r["method"]), "css": _css(r["method"])}
                     for r in s.rows.to_dict("records")],
            "seed_rows": seed_rows,
        })
    template = _environment().get_template("report.html.jinja")
    return template.render(
        css=Markup(_environment().loader.get_source(_environment(), "report.css")[0]),
        protocol=proto, provenance={"git_sha": prov.get("git_sha", "?")}, alpha=alpha,
        headline=_headline(summary), claims=_claims(claims), tests=_tests(summary.comparisons),
        sections=world_sections, extra_sections=[
            {**x, "html": Markup(x["html"])} for x in extra_sections],
        rollouts_per_method=rollouts_per_method, datasets=inputs.datasets,
        study=[{**w, "svg": Markup(w["svg"]), "refs": [
            {"name": methods.display_name(m), "css": _css(m), **values} for m, values in w["refs"].items()]}
            for w in study],
        study_counts=list(study_counts), main_count=(inputs.params.get("ingest") or {}).get("demos_per_task"),
        provenance_rows=provenance_rows, packages=sorted((prov.get("packages") or {}).items()),
        stage_rows=_stage_rows(inputs.stage_runs),
        params_yaml=yaml.safe_dump(inputs.params, sort_keys=False) if inputs.params else "",
    )
