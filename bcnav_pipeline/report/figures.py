"""The report's figures as bytes (no files written here): the paper's Fig. 4 (bars, with a
third panel for the berth) as SVG and Fig. 3 (world map with demonstrations and rollouts) as
PNG. matplotlib with the Agg backend;
output is deterministic for the same input (fixed SVG hash salt, no dates in metadata).
"""

from __future__ import annotations

import io
import logging
import math
import re
from collections.abc import Callable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon

from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.worlds import World

logger = logging.getLogger(__name__)

METHOD_COLORS: dict[str, str] = {
    methods.PROPOSED: "#7b3fa0",
    methods.BOJARSKI: "#e08a1e",
    methods.PFEIFFER: "#2e9d4a",
    methods.PLANNER: "#7f7f7f",
    methods.BC_PRETRAIN_ONLY: "#b99ad0",
    methods.BC_HUMAN_ONLY: "#d0608f",
    methods.BC_MASKED: "#2d5fa8",
    methods.BC_SEPARATE: "#3fa0a0",
    methods.HUMAN_ROUTE: "#8c6d31",
}
HUMAN_COLOR = "#111111"


def method_color(method: str) -> str:
    return METHOD_COLORS.get(method, "#444444")


def _rc() -> dict:
    return {"svg.hashsalt": "bcnav", "svg.fonttype": "none", "font.size": 9, "axes.spines.top": False,
            "axes.spines.right": False}


def figure_to_svg(fig: plt.Figure) -> str:
    """The figure as an inline ``<svg>`` element (XML prolog and DOCTYPE removed)."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None}, bbox_inches="tight")
    plt.close(fig)
    text = buf.getvalue()
    start = text.find("<svg")
    return re.sub(r"\s+$", "", text[start:])


def figure_to_png(fig: plt.Figure, dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None}, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# Fig. 4: inverse MHD, success rate and target clearance per method
# ---------------------------------------------------------------------------------------------

#: Marks over a row whose per-trial difference to bc is significant: bc higher / bc lower.
BC_HIGHER_MARK = "\u25b2"
BC_LOWER_MARK = "\u25bc"


def significance_mark(significant: bool, direction: int) -> str:
    """The mark over another row's bar: which way bc differs, when the test is significant."""
    if not significant or direction == 0:
        return ""
    return BC_HIGHER_MARK if direction > 0 else BC_LOWER_MARK


def _bars(ax: Axes, rows: pd.DataFrame, value: str, err_low: np.ndarray, err_high: np.ndarray,
          marks: Mapping[str, str], title: str, ylabel: str, primary: Sequence[str]) -> None:
    names = list(rows["method"])
    x = np.arange(len(names), dtype=float)
    extra_start = sum(1 for m in names if m in primary)
    x[extra_start:] += 0.6  # gap between the paper's methods and the other rows
    values = rows[value].to_numpy(dtype=float)
    heights = np.nan_to_num(values, nan=0.0)
    errors = np.stack([np.nan_to_num(err_low, nan=0.0), np.nan_to_num(err_high, nan=0.0)])
    colors = [HUMAN_COLOR if m == methods.HUMAN else method_color(m) for m in names]
    bars = ax.bar(x, heights, yerr=errors, color=colors, capsize=3, edgecolor="black",
                  linewidth=0.5, error_kw={"elinewidth": 0.8})
    for bar, method in zip(bars, names):
        if method not in primary:
            bar.set_hatch("//")
            bar.set_alpha(0.75)
    top = float(np.max(heights + errors[1])) if len(heights) else 1.0
    top = top if top > 0 else 1.0
    for xi, h, e, method, v in zip(x, heights, errors[1], names, values):
        if math.isnan(v):
            ax.text(xi, top * 0.02, "n/a", ha="center", va="bottom", fontsize=7)
        if marks.get(method):
            ax.text(xi, h + e + top * 0.03, marks[method], ha="center", va="bottom", fontsize=9)
    if 0 < extra_start < len(names):
        ax.axvline((x[extra_start - 1] + x[extra_start]) / 2, color="#999999", linestyle="--",
                   linewidth=0.8)
    ax.set_xticks(x, [methods.display_name(m) for m in names], rotation=35, ha="right")
    ax.set_ylim(0, top * 1.2)
    ax.set_title(title)
    ax.set_ylabel(ylabel)


def fig4_svg(
    rows: pd.DataFrame,
    marks: Mapping[tuple[str, str], str],
    title: str,
    primary: Sequence[str] = (methods.PROPOSED, *methods.BASELINES),
) -> str:
    """Fig. 4 for one world, one bar per row of ``rows`` (summary rows of one world, in display
    order): the inverse MHD and the success rate with standard errors over trials (the
    paper's panels), and the median target clearance with its interquartile range; the held-out
    humans' bars (black) are the reference. ``marks[(metric, method)]`` is the mark drawn over
    that row's bar (:func:`significance_mark`)."""
    without_human = rows[rows["method"] != methods.HUMAN]
    panels = (
        (rows, "inv_mhd_mean", "inv_mhd", "Trajectory similarity to human demos",
         "Hausdorff distance$^{-1}$ [1/m]"),
        (without_human, "success_rate", "success", "Successful navigation rate", "success rate"),
        (rows, "target_clearance_median_m", "target_clearance", "Berth: target clearance",
         "median closest approach [m]"),
    )
    with plt.rc_context(_rc()):
        fig, axes = plt.subplots(1, 3, figsize=(12.5, 3.5))
        for ax, (data, value, metric, panel_title, ylabel) in zip(axes, panels):
            if metric == "target_clearance":
                mid = data[value].to_numpy(dtype=float)
                low = mid - data["target_clearance_q25_m"].to_numpy(dtype=float)
                high = data["target_clearance_q75_m"].to_numpy(dtype=float) - mid
            else:
                err = "inv_mhd_se" if metric == "inv_mhd" else "success_se"
                low = high = data[err].to_numpy(dtype=float)
            _bars(ax, data, value, low, high,
                  {m: v for (k, m), v in marks.items() if k == metric}, panel_title, ylabel,
                  primary)
        axes[1].set_ylim(0, 1.15)
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        return figure_to_svg(fig)


# ---------------------------------------------------------------------------------------------
# Fig. 3: the world map with demonstrations and rollouts
# ---------------------------------------------------------------------------------------------


def _obstacle_corners(center: tuple[float, float], half: tuple[float, float], yaw: float
                      ) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-half[0], -half[1]], [half[0], -half[1]], [half[0], half[1]],
                      [-half[0], half[1]]])
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center)


def draw_world(world: World, ax: Axes) -> Axes:
    """Obstacles of ``world`` on ``ax``: walls grey, target-labelled obstacles blue, others
    orange; tasks' starts and goals are left to the caller. Fallback for the sim teammate's
    :func:`bcnav_pipeline.viz.render_world_map`."""
    for ob in world.obstacles:
        if ob.label == "wall":
            color = "#8c8c8c"
        elif ob.label in world.target_labels:
            color = "#2b6fd6"
        else:
            color = "#f08a24"
        if ob.shape == "cylinder":
            ax.add_patch(Circle(ob.center_xy_m, ob.radius_m, facecolor=color, edgecolor="black",
                                linewidth=0.4))
        else:
            corners = _obstacle_corners(ob.center_xy_m, ob.half_extents_xy_m(), ob.yaw_rad)
            ax.add_patch(Polygon(corners, closed=True, facecolor=color, edgecolor="black",
                                 linewidth=0.4))
    ax.set_xlim(0, world.size_xy_m[0])
    ax.set_ylim(0, world.size_xy_m[1])
    ax.set_aspect("equal")
    return ax


def _map_renderer() -> Callable[[World, Axes], Axes]:
    """The sim teammate's renderer when it exists, else :func:`draw_world`."""
    try:
        from bcnav_pipeline.viz import render_world_map  # type: ignore[attr-defined]
    except ImportError:
        return draw_world

    def render(world: World, ax: Axes) -> Axes:
        try:
            out = render_world_map(world, ax=ax, show_tasks=False, show_spawn_regions=False,
                                   legend=False)
        except Exception:  # a renderer bug must not cost the whole report
            logger.exception("viz.render_world_map failed; drawing the world myself")
            ax.cla()
            return draw_world(world, ax)
        return out if isinstance(out, Axes) else ax

    return render


def world_map_png(
    world: World,
    *,
    demos: Mapping[str, Sequence[np.ndarray]],
    average_demos: Mapping[str, np.ndarray],
    rollouts: Mapping[str, Sequence[tuple[np.ndarray, bool]]],
    title: str,
) -> bytes:
    """Fig. 3 for one world: obstacles, per task the human demos (thin black), their average
    (dashed black), and sample rollouts ``(xy, success)`` of each method (coloured; solid when
    successful, dotted when not), start (o) and goal (*) of each eval task."""
    with plt.rc_context(_rc()):
        width, depth = world.size_xy_m
        scale = 7.5 / max(width, depth)
        fig, ax = plt.subplots(figsize=(max(3.0, width * scale) + 1.8, max(2.5, depth * scale)))
        _map_renderer()(world, ax)
        for task_id, task_demos in demos.items():
            for d in task_demos:
                ax.plot(d[:, 0], d[:, 1], color=HUMAN_COLOR, linewidth=0.6, alpha=0.5)
            if task_id in average_demos:
                avg = average_demos[task_id]
                ax.plot(avg[:, 0], avg[:, 1], color=HUMAN_COLOR, linewidth=1.4, linestyle="--")
        for method, trajectories in rollouts.items():
            for i, (traj, success) in enumerate(trajectories):
                ax.plot(traj[:, 0], traj[:, 1], color=method_color(method),
                        linewidth=1.2 if success else 0.7, alpha=0.9 if success else 0.5,
                        linestyle="-" if success else ":",
                        label=methods.display_name(method) if i == 0 else None)
        for task_id, task in world.tasks_of_kind("eval").items():
            ax.plot(*task.start_xy_m, marker="o", color="black", markersize=5)
            ax.plot(*task.goal_xy_m, marker="*", color="#d62728", markersize=9)
            ax.annotate(task_id, task.goal_xy_m, textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
        ax.plot([], [], color=HUMAN_COLOR, linewidth=0.6, label="human demos")
        ax.plot([], [], color=HUMAN_COLOR, linewidth=1.4, linestyle="--", label="average demo")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(title)
        fig.tight_layout()
        return figure_to_png(fig)


# ---------------------------------------------------------------------------------------------
# The data-efficiency study: bc against the number of human demonstrations
# ---------------------------------------------------------------------------------------------

STUDY_PANELS = {
    "target_clearance_m": ("Berth: target clearance", "median closest approach [m]"),
    "inv_mhd": ("Trajectory similarity to human demos", "Hausdorff distance$^{-1}$ [1/m]"),
    "success": ("Successful navigation rate", "success rate"),
}
REFERENCE_STYLES = {methods.BC_PRETRAIN_ONLY: (method_color(methods.BC_PRETRAIN_ONLY), "--"),
                    methods.HUMAN: (HUMAN_COLOR, ":")}


def study_svg(rows: Sequence[Mapping], refs: Mapping[str, Mapping], values: Sequence[str],
              title: str) -> str:
    """One panel per value: bc's seed mean against the number of human demos per task (``rows``:
    ``count`` and a (mean, low, high) triple per value), error bars the interval over seeds;
    ``refs`` (row -> value -> triple) drawn as horizontal lines."""
    counts = np.array([r["count"] for r in rows], dtype=float)
    with plt.rc_context(_rc()):
        fig, axes = plt.subplots(1, len(values), figsize=(4.2 * len(values), 3.2))
        for ax, value in zip(np.atleast_1d(axes), values):
            triples = np.array([r[value] for r in rows], dtype=float).reshape(-1, 3)
            mean, low, high = triples.T if len(triples) else (np.array([]),) * 3
            ok = np.isfinite(mean)
            errors = np.stack([np.nan_to_num(mean - low)[ok], np.nan_to_num(high - mean)[ok]])
            ax.errorbar(counts[ok], mean[ok], yerr=np.clip(errors, 0, None), color=method_color(methods.PROPOSED),
                        marker="o", capsize=3, linewidth=1.2, label=methods.display_name(methods.PROPOSED))
            for method, per_value in refs.items():
                ref = per_value.get(value, (math.nan,) * 3)[0]
                if math.isfinite(ref):
                    color, style = REFERENCE_STYLES.get(method, ("#444444", "-."))
                    ax.axhline(ref, color=color, linestyle=style, linewidth=1.0,
                               label=methods.display_name(method))
            if len(counts):
                ax.set_xscale("log", base=2)
                ax.set_xlim(counts.min() / 1.3, counts.max() * 1.3)  # also when every value is NaN
                ax.set_xticks(counts, [str(int(c)) for c in counts])
                ax.minorticks_off()
            ax.set_xlabel("human demonstrations per task")
            panel_title, ylabel = STUDY_PANELS.get(value, (value, value))
            ax.set_title(panel_title)
            ax.set_ylabel(ylabel)
        np.atleast_1d(axes)[-1].legend(fontsize=7, loc="best")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        return figure_to_svg(fig)
