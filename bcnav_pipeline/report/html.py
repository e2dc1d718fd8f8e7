"""The report page: one self-contained HTML file (inline CSS, inline SVG, base64 PNG; no
scripts, no external resources). Pure string building, no I/O."""

from __future__ import annotations

import html
import json
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import pandas as pd
import yaml

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.evaluation import methods as Mth
from bcnav_pipeline.evaluation.summary import Summary

if TYPE_CHECKING:
    from bcnav_pipeline.report.build import ReportInputs, WorldSection

CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0;
       color: #222; background: #fafafa; }
main { max-width: 1180px; margin: 0 auto; padding: 1.2em 2em 3em; background: #fff; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ddd;
     padding-bottom: 0.2em; margin-top: 1.8em; } h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.85em; }
th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: right; }
th { background: #f2f2f2; } td.l, th.l { text-align: left; }
tr.extra td { color: #555; font-style: italic; }
td.sig { font-weight: bold; color: #1a7f37; }
figure { margin: 0.8em 0; } figure svg { max-width: 100%; height: auto; }
figure img { max-width: min(100%, 860px); border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
.note { font-size: 0.9em; color: #444; background: #f6f8fa; padding: 0.6em 0.9em;
        border-left: 3px solid #7b3fa0; }
pre { background: #f6f8fa; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
nav ul { columns: 2; font-size: 0.9em; }
"""

Formatter = Callable[[Any], str]


def fmt(value: Any, digits: int = 3) -> str:
    """A number for a table cell ('-' for missing/NaN)."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        return html.escape(str(value))
    if math.isnan(v):
        return "&ndash;"
    if math.isinf(v):
        return "&infin;" if v > 0 else "&minus;&infin;"
    return f"{v:.{digits}f}"


def fmt_p(p: Any) -> str:
    """A p-value: 3 significant digits, '< 1e-6' below that."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "&ndash;"
    p = float(p)
    return "&lt; 1e-6" if p < 1e-6 else f"{p:.3g}"


def _p_text(p: Any) -> str:
    text = fmt_p(p)
    return text if text.startswith("&lt;") else f"= {text}"


def pm(value: Any, err: Any, digits: int = 3) -> str:
    """``value ± err``; just a dash when the value is missing."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "&ndash;"
    return f"{fmt(value, digits)} &plusmn; {fmt(err, digits)}"


def table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str, Formatter]],
          row_class: Callable[[dict[str, Any]], str] | None = None) -> str:
    """An HTML table: ``columns`` = (key, header, formatter); the first column left-aligned."""
    head = "".join(f'<th class="{"l" if i == 0 else ""}">{html.escape(h)}</th>'
                   for i, (_, h, _) in enumerate(columns))
    body = []
    for row in rows:
        cls = row_class(row) if row_class else ""
        cells = "".join(f'<td class="{"l" if i == 0 else ""}">{f(row.get(k))}</td>'
                        for i, (k, _, f) in enumerate(columns))
        body.append(f'<tr class="{cls}">{cells}</tr>')
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _text(v: Any) -> str:
    return html.escape(str(v))


def _p_lookup(comp: pd.DataFrame) -> dict[tuple[str, str, str], dict[str, Any]]:
    if comp.empty:
        return {}
    return {(r["world"], r["metric"], r["other"]): r for r in comp.to_dict("records")}


def _method_rows(section: WorldSection) -> list[dict[str, Any]]:
    pvals = _p_lookup(section.comparisons)
    rows = []
    for r in section.rows.to_dict("records"):
        m = r["method"]
        out = dict(r)
        out["name"] = Mth.display_name(m)
        for metric in ("success", "inv_mhd"):
            c = pvals.get((section.world, metric, m))
            out[f"p_{metric}"] = c["p_value"] if c else None
            out[f"sig_{metric}"] = c["significant"] if c else None
            out[f"alpha_{metric}"] = c["alpha_corrected"] if c else None
        out["success_cell"] = pm(r["success_rate"], r["success_se"])
        out["wilson_cell"] = f"[{fmt(r['success_wilson_low'])}, {fmt(r['success_wilson_high'])}]"
        out["inv_cell"] = pm(r["inv_mhd_mean"], r["inv_mhd_se"])
        rows.append(out)
    return rows


def _p_cell(row: dict[str, Any], metric: str) -> str:
    p = row.get(f"p_{metric}")
    if p is None:
        return "ref." if row["method"] == Mth.PROPOSED else "&ndash;"
    mark = " ***" if row.get(f"sig_{metric}") and row["method"] in Mth.BASELINES else (
        " *" if row.get(f"sig_{metric}") else "")
    return f"{fmt_p(p)}{mark}"


def _identity(v: Any) -> str:
    return "&ndash;" if v is None else str(v)


def _world_table(section: WorldSection) -> str:
    rows = _method_rows(section)
    for r in rows:
        r["p_success_cell"] = _p_cell(r, "success")
        r["p_inv_cell"] = _p_cell(r, "inv_mhd")
    cols = [
        ("name", "method", _text),
        ("n_trials", "trials", fmt),
        ("success_cell", "success rate ± SE", _identity),
        ("wilson_cell", "Wilson 95%", _identity),
        ("p_success_cell", "p (success vs bc)", _identity),
        ("n_success", "successes", fmt),
        ("inv_cell", "MHD⁻¹ ± SE [1/m]", _identity),
        ("p_inv_cell", "p (MHD⁻¹ vs bc)", _identity),
        ("collision_rate", "collisions", lambda v: fmt(v, 2)),
        ("timeout_rate", "timeouts", lambda v: fmt(v, 2)),
        ("decision_steps_mean", "decisions", lambda v: fmt(v, 1)),
        ("path_length_m_mean", "path [m]", lambda v: fmt(v, 1)),
        ("time_s_mean", "time [s]", lambda v: fmt(v, 1)),
        ("min_target_clearance_m_mean", "min target clearance [m]", lambda v: fmt(v, 2)),
    ]
    return table(rows, cols, lambda r: "extra" if r["method"] in Mth.EXTRA_ROWS else "")


def _task_table(trials: pd.DataFrame, world: str) -> str:
    """Tasks as rows, methods as columns: success rate / mean MHD⁻¹ per cell."""
    from bcnav_pipeline.evaluation.summary import per_task_table

    t = per_task_table(trials[trials["world"] == world])
    if t.empty:
        return ""
    methods = Mth.ordered(set(t["method"]))
    head = "".join(f"<th>{html.escape(Mth.display_name(m))}</th>" for m in methods)
    body = []
    for task, g in t.groupby("task_id", sort=True):
        cells = []
        for m in methods:
            r = g[g["method"] == m]
            cells.append("<td>&ndash;</td>" if r.empty else
                         f"<td>{fmt(r.iloc[0]['success_rate'], 2)} / "
                         f"{fmt(r.iloc[0]['inv_mhd_mean'], 2)}</td>")
        body.append(f'<tr><td class="l">{_text(task)}</td>{"".join(cells)}</tr>')
    return (f'<table><thead><tr><th class="l">task</th>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table>")


def _seed_table(section: WorldSection) -> str:
    rows = _method_rows(section)
    for r in rows:
        r["succ_seed"] = (f"{fmt(r['success_seed_mean'])} [{fmt(r['success_seed_ci_low'])}, "
                          f"{fmt(r['success_seed_ci_high'])}]")
        r["inv_seed"] = (f"{fmt(r['inv_mhd_seed_mean'])} [{fmt(r['inv_mhd_seed_ci_low'])}, "
                         f"{fmt(r['inv_mhd_seed_ci_high'])}]")
    cols = [("name", "method", _text), ("n_seeds", "seeds", fmt),
            ("succ_seed", "success: mean over seeds [95% bootstrap CI]", _identity),
            ("inv_seed", "MHD⁻¹: mean over seeds [95% bootstrap CI]", _identity)]
    return table(rows, cols)


def _comparison_table(comp: pd.DataFrame) -> str:
    if comp.empty:
        return "<p>No comparisons (the proposed method is missing).</p>"
    rows = comp.to_dict("records")
    for r in rows:
        r["metric_name"] = "success" if r["metric"] == "success" else "MHD⁻¹"
        r["pair"] = f"bc vs {Mth.display_name(r['other'])}"
    cols = [("world", "world", _text), ("family", "family", _text),
            ("metric_name", "metric", _text), ("pair", "comparison", _text),
            ("n_reference", "n bc", fmt), ("n_other", "n other", fmt),
            ("mean_reference", "mean bc", fmt), ("mean_other", "mean other", fmt),
            ("t_statistic", "Welch t", lambda v: fmt(v, 2)), ("p_value", "p", fmt_p),
            ("alpha_corrected", "Bonferroni α", lambda v: fmt(v, 4)),
            ("significant", "significant", fmt)]
    return table(rows, cols)


def _headline(summary: Summary) -> str:
    m = summary.methods
    if m.empty:
        return "<p>No trials.</p>"
    primary = [x for x in (Mth.PROPOSED, *Mth.BASELINES) if x in set(m["method"])]
    pvals = _p_lookup(summary.comparisons)
    head = "".join(f"<th colspan=2>{html.escape(Mth.display_name(x))}</th>" for x in primary)
    sub = "".join("<th>success</th><th>MHD⁻¹</th>" for _ in primary)
    body = []
    for (suite, role, world), g in m.groupby(["suite", "world_role", "world"], sort=False):
        cells = []
        for x in primary:
            r = g[g["method"] == x]
            if r.empty:
                cells.append("<td>&ndash;</td><td>&ndash;</td>")
                continue
            r = r.iloc[0]
            for metric, val, err in (("success", "success_rate", "success_se"),
                                     ("inv_mhd", "inv_mhd_mean", "inv_mhd_se")):
                c = pvals.get((world, metric, x))
                sig = c is not None and c["significant"]
                ptxt = f"<br><small>p {_p_text(c['p_value'])}</small>" if c else ""
                cells.append(f'<td class="{"sig" if sig else ""}">{pm(r[val], r[err], 2)}'
                             f'{" ***" if sig else ""}{ptxt}</td>')
        body.append(f'<tr><td class="l">{_text(world)}<br><small>{_text(suite)}, {_text(role)}'
                    f"</small></td>{''.join(cells)}</tr>")
    return (f'<table><thead><tr><th class="l" rowspan=2>world</th>{head}</tr><tr>{sub}</tr>'
            f"</thead><tbody>{''.join(body)}</tbody></table>")


def _extra_rows_table(summary: Summary) -> str:
    m = summary.methods
    if m.empty:
        return ""
    pvals = _p_lookup(summary.comparisons)
    rows = []
    for r in m[m["method"].isin([Mth.PROPOSED, *Mth.EXTRA_ROWS])].to_dict("records"):
        rows.append({
            "world": r["world"], "name": Mth.display_name(r["method"]),
            "succ": pm(r["success_rate"], r["success_se"]),
            "p_s": fmt_p(pvals[(r["world"], "success", r["method"])]["p_value"])
            if (r["world"], "success", r["method"]) in pvals else "ref.",
            "inv": pm(r["inv_mhd_mean"], r["inv_mhd_se"]),
            "p_i": fmt_p(pvals[(r["world"], "inv_mhd", r["method"])]["p_value"])
            if (r["world"], "inv_mhd", r["method"]) in pvals else "ref.",
            "clear": r["min_target_clearance_m_mean"], "coll": r["collision_rate"],
        })
    cols = [("world", "world", _text), ("name", "method", _text),
            ("succ", "success ± SE", _identity), ("p_s", "p vs bc", _identity),
            ("inv", "MHD⁻¹ ± SE", _identity), ("p_i", "p vs bc", _identity),
            ("clear", "min target clearance [m]", lambda v: fmt(v, 2)),
            ("coll", "collision rate", lambda v: fmt(v, 2))]
    return table(rows, cols)


def _cell(v: Any) -> str:
    """Text as is, whole numbers without decimals, other numbers with 3."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return _text(v)
    return fmt(v, 0 if float(v).is_integer() else 3)


def _kv_table(data: dict[str, Any]) -> str:
    rows = [{"k": k, "v": v} for k, v in data.items()]
    return table(rows, [("k", "", _text), ("v", "", lambda v: _text(v) if not isinstance(
        v, float) else fmt(v, 3))])


def _stage_timing_rows(stage_runs: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    keys = ("wall_s", "wall_time_s", "duration_s", "elapsed_s", "seconds")
    rows = []
    for name, run in stage_runs.items():
        wall = next((run[k] for k in keys if isinstance(run.get(k), (int, float))), None)
        seeds = run.get("seeds")
        rows.append({"stage": name, "wall": wall,
                     "sha": str(run.get("git_sha") or "")[:12],
                     "status": str(run.get("status", "")),
                     "started": str(run.get("started_at", ""))[:19],
                     "seeds": json.dumps(seeds, sort_keys=True) if seeds else ""})
    return rows


def render_page(*, inputs: ReportInputs, summary: Summary, sections: list[WorldSection],
                params: ReportParams) -> str:
    """The whole page as a string."""
    proto = inputs.protocol
    prov = inputs.provenance
    parts: list[str] = []
    add = parts.append
    add("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<title>bcnav evaluation report</title>"
        f"<style>{CSS}</style></head><body><main>")
    add("<h1>bcnav: behaviour cloning between global and local planner</h1>")
    add("<p>Evaluation of the proposed method (Cèsar-Tondreau et al., Front. Robot. AI 2021) "
        "against the end-to-end baselines of Bojarski et al. (2016) and Pfeiffer et al. (2018), "
        f"with reference and ablation rows. Git commit <code>{_text(prov.get('git_sha', '?'))}"
        "</code>.</p>")
    toc = "".join(f"<li><a href='#w-{_text(s.world)}'>{_text(s.world)} ({_text(s.suite)}, "
                  f"{_text(s.role)})</a></li>" for s in sections)
    add(f"<nav><ul>{toc}<li><a href='#extra'>Extra rows</a></li><li><a href='#tests'>"
        "All tests</a></li><li><a href='#data'>Datasets</a></li><li><a href='#prov'>"
        "Provenance</a></li></ul></nav>")

    add("<h2 id='protocol'>Protocol</h2>")
    budget = proto.get("baseline_time_budget_s")
    add("<p class='note'>"
        f"Success: the robot ends within {fmt(proto.get('success_radius_m'), 2)} m of the goal. "
        f"Failure: a collision, or more than {_text(proto.get('max_decisions', '?'))} decision "
        "steps. The end-to-end baselines (Bojarski, Pfeiffer) act at the control rate and get "
        f"the same simulated-time budget: <b>{fmt(budget, 1)} s</b> "
        f"({_text(proto.get('max_decisions', '?'))} decisions × "
        f"{fmt(proto.get('decision_time_s'), 1)} s). "
        f"{_text(proto.get('trials_per_task', '?'))} trials per task, method and seed; trial k "
        "has the same start jitter and sensor noise for every method. Error bars and ± are "
        "standard errors over trials (all tasks of a world pooled). MHD⁻¹ is the inverse "
        "modified Hausdorff distance (Dubuisson &amp; Jain 1994) between each successful "
        "trajectory and the average held-out human demonstration of its task. Welch t-tests "
        f"of bc against each baseline, Bonferroni-corrected: α = {fmt(params.alpha, 2)} / "
        f"{len(Mth.BASELINES)} = {fmt(params.alpha / len(Mth.BASELINES), 4)}; *** marks a "
        "significant difference. The extra rows form a second family (exploratory, corrected "
        "over their own number; * in tables).</p>")

    add("<h2 id='headline'>Headline</h2>")
    add(_headline(summary))

    for s in sections:
        add(f"<h2 id='w-{_text(s.world)}'>{_text(s.world)} <small>({_text(s.suite)} suite, "
            f"{_text(s.role)} world)</small></h2>")
        add(f"<figure class='fig4'>{s.fig4_svg}<figcaption>Fig. 4 analogue: inverse modified "
            "Hausdorff distance of successful trials (left) and success rate (right); "
            "error bars: standard error over trials; ***: Welch test against bc significant "
            "at the Bonferroni-corrected level. Hatched: extra rows.</figcaption></figure>")
        add(f"<figure class='fig3'><img alt='map of {_text(s.world)}' src='{s.fig3_data_uri}'>"
            "<figcaption>Fig. 3 analogue: the world (hatched: target-labelled obstacles the "
            "human keeps a wide berth from), held-out human demonstrations (thin black) and their "
            f"average (dashed), up to {params.rollouts_per_method_in_map} sample rollout(s) per "
            "method and task, successful ones first (solid: successful, "
            "dotted: failed).</figcaption></figure>")
        add("<h3>All metrics</h3>")
        add(_world_table(s))
        add("<h3>Per task: success rate / mean MHD⁻¹ [1/m]</h3>")
        add(_task_table(inputs.trials, s.world))
        if int(s.rows["n_seeds"].max() if not s.rows.empty else 0) > 1:
            add("<h3>Over training seeds</h3>")
            add(_seed_table(s))

    add("<h2 id='extra'>Extra rows: reference and ablations</h2>")
    add("<p>Planner alone (the classical stack, reference), bc without fine-tuning, bc trained "
        "on human data only, and bc with the obstacle mask (never a waypoint inside the "
        "inflated obstacles, paper §5).</p>")
    add(_extra_rows_table(summary))

    add("<h2 id='tests'>All tests</h2>")
    add(_comparison_table(summary.comparisons))

    add("<h2 id='data'>Datasets</h2>")
    if inputs.datasets:
        add(table(inputs.datasets, [(k, k, _cell) for k in inputs.datasets[0]]))
    else:
        add("<p>No dataset summaries available.</p>")

    add("<h2 id='prov'>Provenance</h2>")
    seeds = {"training seeds": proto.get("training_seeds"),
             "evaluation seed (trial k: start jitter and sensor noise)":
             proto.get("evaluation_seed"), "bootstrap seed": 0}
    add(_kv_table({**{k: v for k, v in prov.items() if k != "packages"},
                   **{k: v for k, v in seeds.items() if v is not None}}))
    if prov.get("packages"):
        add("<h3>Package versions</h3>")
        add(_kv_table(prov["packages"]))
    if inputs.stage_runs:
        add("<h3>Stage runs</h3>")
        add(table(_stage_timing_rows(inputs.stage_runs),
                  [("stage", "stage", _text), ("status", "status", _text),
                   ("started", "started (UTC)", _text),
                   ("wall", "wall time [s]", lambda v: fmt(v, 1)),
                   ("sha", "git SHA", _text), ("seeds", "seeds", _text)]))
    if inputs.params:
        add("<details><summary>Parameters (params.yaml, resolved)</summary><pre>"
            f"{html.escape(yaml.safe_dump(inputs.params, sort_keys=False))}</pre></details>")
    add("</main></body></html>")
    return "\n".join(parts)
