"""pybullet simulation of the built-in worlds with a Husky-sized robot (the only package that
imports pybullet).

Public API::

    from bcnav_pipeline.sim import Simulation, StepResult, Scan

    with Simulation(load_world("simple_train"), params.sim, seed=0) as sim:
        sim.set_pose(5.0, 1.5, math.pi / 2)
        scan = sim.scan()                  # Scan(lidar_m (72,), semantic (72,))
        result = sim.step(0.5, 0.0)        # StepResult(pose (3,), collided)

The pybullet parts load on first use, so :mod:`.kinematic` (the kinematic motion model, numba
only), which the navigation's compiled drive loop runs, imports without pybullet.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bcnav_pipeline.sim.sensors import Scan
    from bcnav_pipeline.sim.simulation import Simulation, StepResult

__all__ = ["Scan", "Simulation", "StepResult"]


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    try:
        import pybullet  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "bcnav_pipeline.sim needs pybullet (pip install pybullet); it is a core dependency"
        ) from exc
    from bcnav_pipeline.sim import sensors, simulation

    return {"Scan": sensors.Scan, "Simulation": simulation.Simulation,
            "StepResult": simulation.StepResult}[name]
