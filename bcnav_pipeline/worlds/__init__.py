"""Declarative worlds: walls, labelled obstacles, named tasks and spawn regions.

Public API::

    from bcnav_pipeline.worlds import load_world, list_worlds, World
"""

from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, Task, World, WorldFileError
from bcnav_pipeline.worlds.loader import list_worlds, load_world, load_world_file

__all__ = [
    "Obstacle",
    "SpawnRegion",
    "Task",
    "World",
    "WorldFileError",
    "list_worlds",
    "load_world",
    "load_world_file",
]
