"""The report's figures as bytes (no files written here): the paper's Fig. 4 (bars) as SVG and
Fig. 3 (world map with demonstrations and rollouts) as PNG. matplotlib with the Agg backend;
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

from bcnav_pipeline.evaluation import methods as Mth
from bcnav_pipeline.worlds import World

logger = logging.getLogger(__name__)

METHOD_COLORS: dict[str, str] = {
    Mth.PROPOSED: "#7b3fa0",
    Mth.BOJARSKI: "#e08a1e",
    Mth.PFEIFFER: "#2e9d4a",
    Mth.PLANNER: "#7f7f7f",
    Mth.BC_PRETRAIN_ONLY: "#b99ad0",
    Mth.BC_HUMAN_ONLY: "#d0608f",
    Mth.BC_MASKED: "#2d5fa8",
}
HUMAN_COLOR = "#111111"
SIGNIFICANCE_MARK = "***"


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
# Fig. 4: success rate and inverse MHD per method
# ---------------------------------------------------------------------------------------------


def _bars(ax: Axes, rows: pd.DataFrame, value: str, err: str, marks: Mapping[str, bool],
          title: str, ylabel: str, primary: Sequence[str]) -> None:
    methods = list(rows["method"])
    x = np.arange(len(methods), dtype=float)
    extra_start = sum(1 for m in methods if m in primary)
    x[extra_start:] += 0.6  # gap between the paper's methods and the extra rows
    values = rows[value].to_numpy(dtype=float)
    errors = np.nan_to_num(rows[err].to_numpy(dtype=float), nan=0.0)
    heights = np.nan_to_num(values, nan=0.0)
    colors = [method_color(m) for m in methods]
    bars = ax.bar(x, heights, yerr=errors, color=colors, capsize=3, edgecolor="black",
                  linewidth=0.5, error_kw={"elinewidth": 0.8})
    for bar, method in zip(bars, methods):
        if method not in primary:
            bar.set_hatch("//")
            bar.set_alpha(0.75)
    top = float(np.max(heights + errors)) if len(heights) else 1.0
    top = top if top > 0 else 1.0
    for xi, h, e, method, v in zip(x, heights, errors, methods, values):
        if math.isnan(v):
            ax.text(xi, top * 0.02, "n/a", ha="center", va="bottom", fontsize=7)
        if marks.get(method, False):
            ax.text(xi, h + e + top * 0.03, SIGNIFICANCE_MARK, ha="center", va="bottom",
                    fontsize=10, fontweight="bold")
    if extra_start < len(methods):
        ax.axvline((x[extra_start - 1] + x[extra_start]) / 2 if extra_start else -0.5,
                   color="#999999", linestyle="--", linewidth=0.8)
    ax.set_xticks(x, [Mth.display_name(m) for m in methods], rotation=35, ha="right")
    ax.set_ylim(0, top * 1.2)
    ax.set_title(title)
    ax.set_ylabel(ylabel)


def success_mhd_bars_svg(
    rows: pd.DataFrame,
    marks: Mapping[tuple[str, str], bool],
    title: str,
    primary: Sequence[str] = (Mth.PROPOSED, *Mth.BASELINES),
) -> str:
    """Fig. 4 for one world: left the inverse MHD, right the success rate, bars per method
    (``rows``: summary rows of one world, in display order) with standard-error bars and ***
    over a baseline whose difference to ``bc`` is significant. ``marks[(metric, method)]``."""
    with plt.rc_context(_rc()):
        fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4))
        _bars(axes[0], rows, "inv_mhd_mean", "inv_mhd_se",
              {m: v for (metric, m), v in marks.items() if metric == "inv_mhd"},
              "Trajectory similarity to human demos", "Hausdorff distance$^{-1}$ [1/m]",
              primary)
        _bars(axes[1], rows, "success_rate", "success_se",
              {m: v for (metric, m), v in marks.items() if metric == "success"},
              "Successful navigation rate", "success rate", primary)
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
                        label=Mth.display_name(method) if i == 0 else None)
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
