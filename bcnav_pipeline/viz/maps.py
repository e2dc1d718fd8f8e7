"""Top-down world maps (paper Fig. 3): obstacles coloured by label, tasks as start -> goal
arrows, spawn regions, and optional trajectories. matplotlib without pyplot (Agg canvas), so it
works headless and never touches global backend state. No file I/O here: callers save the
returned figure (``fig.savefig(path)``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, FancyArrowPatch, Patch, Polygon, Rectangle

from bcnav_pipeline.worlds.geometry import box_corners_xy
from bcnav_pipeline.worlds.model import World

# Colours of the labels used by the built-in worlds; other labels get tab10 colours.
LABEL_COLOURS: dict[str, str] = {
    "wall": "#3c3c3c",
    "brick_wall": "#a0522d",
    "blue_box": "#1f5fd6",
    "jersey_barrier": "#ff8c1a",
    "building": "#b8b2a7",
    "crate_orange": "#ff7f0e",
    "crate_red": "#d62728",
    "lamp_post": "#111111",
}
_FALLBACK = ("#17becf", "#bcbd22", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#2ca02c")
TASK_COLOURS = {"human": "#7b2cbf", "eval": "#1b7f3b"}
TRAJECTORY_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")

Trajectories = Mapping[str, Sequence[np.ndarray]] | Sequence[np.ndarray]


def label_colour(label: str, labels_in_order: Sequence[str] = ()) -> str:
    """Colour of a semantic label (stable for the built-in labels)."""
    if label in LABEL_COLOURS:
        return LABEL_COLOURS[label]
    unknown = [name for name in labels_in_order if name not in LABEL_COLOURS]
    index = unknown.index(label) if label in unknown else abs(hash(label))
    return _FALLBACK[index % len(_FALLBACK)]


def _draw_obstacles(ax: Axes, world: World) -> list[Patch]:
    labels = list(dict.fromkeys(o.label for o in world.obstacles))
    targets = set(world.target_labels)
    for obstacle in world.obstacles:
        colour = label_colour(obstacle.label, labels)
        is_target = obstacle.label in targets
        style = {
            "facecolor": colour,
            "edgecolor": "black" if is_target else colour,
            "linewidth": 1.6 if is_target else 0.5,
            "hatch": "//" if is_target else None,
            "zorder": 2,
        }
        if obstacle.shape == "cylinder":
            assert obstacle.radius_m is not None
            # Thin posts are drawn at least 0.25 m wide so they stay visible on large maps.
            ax.add_patch(Circle(obstacle.center_xy_m, max(obstacle.radius_m, 0.25), **style))
        else:
            assert obstacle.size_xy_m is not None
            corners = box_corners_xy(obstacle.center_xy_m, obstacle.size_xy_m, obstacle.yaw_rad)
            ax.add_patch(Polygon(corners, closed=True, **style))
    handles = []
    for label in labels:
        is_target = label in targets
        handles.append(
            Patch(
                facecolor=label_colour(label, labels),
                edgecolor="black" if is_target else "none",
                hatch="//" if is_target else None,
                label=f"{label.replace('_', ' ')}{' (avoidance target)' if is_target else ''}",
            )
        )
    return handles


def _draw_spawn_regions(ax: Axes, world: World) -> list[Patch]:
    for region in world.spawn_regions:
        (x0, y0), (x1, y1) = region.min_xy_m, region.max_xy_m
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                facecolor="#8fd19e",
                alpha=0.25,
                edgecolor="#3a9d5d",
                linestyle="--",
                linewidth=0.8,
                zorder=1,
            )
        )
    if not world.spawn_regions:
        return []
    return [Patch(facecolor="#8fd19e", alpha=0.4, edgecolor="#3a9d5d", linestyle="--", label="spawn region")]


def _draw_tasks(ax: Axes, world: World, scale_m: float) -> list[Line2D]:
    kinds_seen: list[str] = []
    for task_id, task in world.tasks.items():
        colour = TASK_COLOURS.get(task.kind, "#444444")
        if task.kind not in kinds_seen:
            kinds_seen.append(task.kind)
        (sx, sy), (gx, gy) = task.start_xy_m, task.goal_xy_m
        ax.add_patch(
            FancyArrowPatch(
                (sx, sy),
                (gx, gy),
                arrowstyle="-|>",
                mutation_scale=14,
                color=colour,
                linewidth=1.6,
                linestyle=(0, (4, 2)),
                shrinkA=0,
                shrinkB=2,
                zorder=4,
            )
        )
        ax.plot([sx], [sy], marker="o", markersize=6, color=colour, zorder=5)
        ax.plot(
            [gx],
            [gy],
            marker="*",
            markersize=12,
            color=colour,
            markeredgecolor="white",
            markeredgewidth=0.6,
            zorder=5,
        )
        heading = 0.6 * scale_m
        ax.plot(
            [sx, sx + heading * math.cos(task.start_yaw_rad)],
            [sy, sy + heading * math.sin(task.start_yaw_rad)],
            color=colour,
            linewidth=2.5,
            zorder=5,
            solid_capstyle="round",
        )
        ax.annotate(
            task_id,
            (sx, sy),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color=colour,
            fontweight="bold",
            zorder=6,
            bbox={
                "boxstyle": "round,pad=0.15",
                "facecolor": "white",
                "edgecolor": colour,
                "linewidth": 0.6,
                "alpha": 0.85,
            },
        )
    names = {"human": "human-demonstration task", "eval": "evaluation task"}
    return [
        Line2D(
            [],
            [],
            color=TASK_COLOURS.get(k, "#444444"),
            linestyle=(0, (4, 2)),
            marker="o",
            label=f"{names.get(k, k)} (start -> goal *)",
        )
        for k in kinds_seen
    ]


def _draw_trajectories(
    ax: Axes, trajectories: Trajectories, colours: Mapping[str, str] | None
) -> list[Line2D]:
    groups = trajectories if isinstance(trajectories, Mapping) else {"trajectory": trajectories}
    handles = []
    for index, (name, paths) in enumerate(groups.items()):
        colour = (colours or {}).get(name, TRAJECTORY_COLOURS[index % len(TRAJECTORY_COLOURS)])
        for path in paths:
            xy = np.asarray(path, dtype=float)[:, :2]
            ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.2, alpha=0.8, zorder=3)
        if len(paths):
            handles.append(Line2D([], [], color=colour, linewidth=1.5, label=f"{name} ({len(paths)})"))
    return handles


def render_world_map(
    world: World,
    ax: Axes | None = None,
    trajectories: Trajectories | None = None,
    trajectory_colours: Mapping[str, str] | None = None,
    show_tasks: bool = True,
    show_spawn_regions: bool = True,
    legend: bool = True,
    title: str | None = None,
) -> Figure:
    """Draw ``world`` top-down on ``ax`` (a new figure sized to the world when None).

    ``trajectories``: a list of (N, >=2) arrays of world-frame x, y (extra columns such as yaw
    are ignored), or a mapping group name -> list of arrays (one colour and legend entry per
    group, e.g. ``{"human": [...], "bc": [...]}``). Target-labelled obstacles are hatched with
    a black edge. Returns the figure.
    """
    width, depth = world.size_xy_m
    if ax is None:
        fig_w = 11.5  # about 8 in of map plus the legend on the right
        fig_h = max(4.0, min(9.5, 8.0 * depth / width + 1.4))
        fig = Figure(figsize=(fig_w, fig_h), layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
    fig = ax.figure
    scale_m = max(width, depth) / 20.0
    handles: list = []
    if show_spawn_regions:
        handles += _draw_spawn_regions(ax, world)
    handles = _draw_obstacles(ax, world) + handles
    if trajectories is not None:
        handles += _draw_trajectories(ax, trajectories, trajectory_colours)
    if show_tasks:
        handles += _draw_tasks(ax, world, scale_m)
    ax.set_xlim(-0.02 * width, 1.02 * width)
    ax.set_ylim(-0.02 * depth, 1.02 * depth)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.3, alpha=0.5, zorder=0)
    ax.set_axisbelow(True)
    ax.set_title(title if title is not None else f"{world.name} ({width:g} x {depth:g} m)")
    if legend:
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=8,
            frameon=False,
            borderaxespad=0.0,
        )
    return fig  # type: ignore[return-value]
