"""Maps of worlds, demonstrations and rollouts (matplotlib, Agg canvas, no pyplot).

Public API::

    render_world_map(world, ax=None, trajectories=None, ...) -> Figure
    LABEL_COLOURS, label_colour(label)
"""

from bcnav_pipeline.viz.maps import LABEL_COLOURS, label_colour, render_world_map

__all__ = ["LABEL_COLOURS", "label_colour", "render_world_map"]
