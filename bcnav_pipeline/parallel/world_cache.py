"""Per-process cache of the heavy things a job needs for a world: its pybullet
:class:`~bcnav_pipeline.sim.Simulation` and its :class:`~bcnav_pipeline.nav.stack.NavStack`.

Building them takes longer than many jobs, so every process (the caller's, a pool worker, a Ray
worker) builds each once per world file and sim/nav params and reuses it for every later job
there. Jobs must leave no state behind that changes a later job's result (set the pose, pass
the trial's own random generator to ``scan``). A changed world file or params gets new objects;
the least recently used ones are closed beyond :data:`MAX_CACHED` of each kind.
"""

from __future__ import annotations

import atexit
from collections import OrderedDict
from typing import TYPE_CHECKING, Any

from bcnav_pipeline.config import NavParams, SimParams
from bcnav_pipeline.worlds.loader import load_world

if TYPE_CHECKING:
    from bcnav_pipeline.nav.stack import NavStack
    from bcnav_pipeline.sim import Simulation

#: Simulations (and, apart, nav stacks) kept per process.
MAX_CACHED = 8

_simulations: OrderedDict[tuple[str, ...], Any] = OrderedDict()
_nav_stacks: OrderedDict[tuple[str, ...], Any] = OrderedDict()


def _world_key(world_name: str, sim: SimParams) -> tuple[Any, str]:
    world = load_world(world_name, robot=sim.robot)
    return world, world.model_dump_json()


def _remember(cache: OrderedDict[tuple[str, ...], Any], key: tuple[str, ...], value: Any) -> Any:
    cache[key] = value
    while len(cache) > MAX_CACHED:
        _, old = cache.popitem(last=False)
        close = getattr(old, "close", None)
        if close is not None:
            close()
    return value


def cached_simulation(world_name: str, sim: SimParams) -> Simulation:
    """This process's simulation of ``world_name`` with ``sim`` params (its own generator is
    seeded 0 when built)."""
    world, world_json = _world_key(world_name, sim)
    key = (world_name, world_json, sim.model_dump_json())
    if key in _simulations:
        _simulations.move_to_end(key)
        return _simulations[key]
    from bcnav_pipeline.sim import Simulation  # pybullet only where a simulation is needed

    return _remember(_simulations, key, Simulation(world, sim, seed=0))


def cached_nav_stack(world_name: str, nav: NavParams, sim: SimParams) -> NavStack:
    """This process's navigation stack of ``world_name`` (see ``NavStack.build``)."""
    world, world_json = _world_key(world_name, sim)
    key = (world_name, world_json, nav.model_dump_json(), sim.model_dump_json())
    if key in _nav_stacks:
        _nav_stacks.move_to_end(key)
        return _nav_stacks[key]
    from bcnav_pipeline.nav.stack import NavStack

    stack = NavStack.build(world, nav, sim)
    return _remember(_nav_stacks, key, stack)


def world_runtime(world_name: str, sim: SimParams, nav: NavParams) -> tuple[Simulation, NavStack]:
    """``(simulation, nav stack)`` of a world, both from this process's cache."""
    return cached_simulation(world_name, sim), cached_nav_stack(world_name, nav, sim)


def release_worlds() -> None:
    """Close and forget this process's simulations and nav stacks (also run at exit)."""
    for cache in (_simulations, _nav_stacks):
        while cache:
            _, value = cache.popitem()
            close = getattr(value, "close", None)
            if close is not None:
                close()


atexit.register(release_worlds)
