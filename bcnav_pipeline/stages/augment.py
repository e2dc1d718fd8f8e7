"""Stage augment: ``*_segments`` -> ``*_train`` (paper §4.2.1, §3.1).

Every decision sample becomes three training samples, main, +45 deg and -45 deg corrective
frames, each with m-stacked features (the corrective state on top of the m-1 preceding
main-frame states, zeros before the episode start; :mod:`bcnav_pipeline.transforms.augment`).
``augment.enabled: false`` keeps only the main frames (an ablation). Otherwise, with
``augment.lateral_shift_m`` above 0, the human datasets also get lateral corrective frames
(:mod:`bcnav_pipeline.transforms.lateral`), scanned in the demonstration's world. Each (suite,
kind) dataset is a unit of work: unchanged ones are carried over (:meth:`StageContext.reuse`).
"""

from __future__ import annotations

from contextlib import ExitStack
from typing import TYPE_CHECKING

import numpy as np

from bcnav_pipeline.config import Params
from bcnav_pipeline.data.episode import Episode
from bcnav_pipeline.data.features import train_features
from bcnav_pipeline.data.provenance import stage_provenance
from bcnav_pipeline.data.reader import read_episodes
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.stages.segment import DECISION_FPS, KINDS
from bcnav_pipeline.transforms.augment import DecisionSamples
from bcnav_pipeline.transforms.episodes import augment_episodes
from bcnav_pipeline.transforms.lateral import LateralFrames, lateral_frames
from bcnav_pipeline.worlds.loader import load_world

if TYPE_CHECKING:
    from bcnav_pipeline.sim import Simulation

NAME = "augment"


def _inputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_segments" for suite in params.suites for kind in KINDS]


def _outputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_train" for suite in params.suites for kind in KINDS]


class _LateralMaker:
    """The left and right lateral frames of an episode, scanned in its world (one simulation
    per world, closed with the maker; lidar noise, if any, from a generator seeded with the
    episode's seed)."""

    def __init__(self, p: Params, resources: ExitStack) -> None:
        self._p = p
        self._resources = resources
        self._sims: dict[str, Simulation] = {}

    def _sim(self, world_name: str) -> Simulation:
        if world_name not in self._sims:
            from bcnav_pipeline.sim import Simulation  # pybullet only where frames are scanned

            world = load_world(world_name, robot=self._p.sim.robot)
            self._sims[world_name] = self._resources.enter_context(Simulation(world, self._p.sim, seed=0))
        return self._sims[world_name]

    def __call__(self, ep: Episode, samples: DecisionSamples) -> tuple[LateralFrames, LateralFrames]:
        sim = self._sim(ep.metadata.world)
        rng = np.random.default_rng(ep.metadata.seed or 0)

        def scan(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            result = sim.scan(rng=rng, pose=pose)
            return result.lidar_m, result.semantic

        shift_m, goal = self._p.augment.lateral_shift_m, ep.metadata.goal
        left, right = (lateral_frames(samples, sign * shift_m, goal, self._p.actions, scan,
                                      sim.in_collision) for sign in (1.0, -1.0))
        return left, right


def run(ctx: StageContext) -> None:
    """Add corrective frames and stack states."""
    p = ctx.params
    features = train_features(p.features.stack_size, p.features.bearing_bins, p.sim.lidar.num_beams)
    shared = ctx.params_slice()  # all of it: the provenance written into the data holds it
    with ExitStack() as resources:
        with_lateral = p.augment.enabled and p.augment.lateral_shift_m > 0
        lateral = _LateralMaker(p, resources) if with_lateral else None
        for suite in p.suites:
            for kind in KINDS:
                _augment_unit(ctx, suite, kind, features, shared, lateral if kind == "human" else None)


def _augment_unit(ctx: StageContext, suite: str, kind: str, features: dict, shared: dict,
                  lateral: _LateralMaker | None) -> None:
    """One (suite, kind) dataset, unless it is carried over unchanged."""
    p = ctx.params
    m, bins = p.features.stack_size, p.features.bearing_bins
    rel_src, rel_out = f"datasets/{suite}/{kind}_segments", f"datasets/{suite}/{kind}_train"
    unit = {"params": shared, "inputs": {rel_src: ctx.input_hash(rel_src)}}
    if ctx.reuse(f"{suite}/{kind}", unit, [rel_out]):
        return
    src = ctx.input_path(rel_src)
    try:
        episodes = augment_episodes(read_episodes(src), p.actions, m, bins, p.augment.rotation_deg,
                                    p.augment.enabled, lateral)
    except ValueError as exc:
        raise StageInputError(f"{src}: {exc}") from None
    summary = write_dataset(
        ctx.output_path(rel_out), f"bcnav/{suite}_{kind}_train",
        DECISION_FPS, features, episodes,
        provenance=stage_provenance(ctx, suite=suite, kind=kind,
                                    rotation_deg=p.augment.rotation_deg,
                                    corrective=p.augment.enabled, stack_size=m,
                                    lateral_shift_m=p.augment.lateral_shift_m if lateral else 0.0),
    )
    ctx.record(f"{suite}.{kind}.episodes", summary.num_episodes)
    ctx.record(f"{suite}.{kind}.samples", summary.num_frames)
    if lateral is not None:
        ctx.record(f"{suite}.{kind}.lateral_frames",
                   sum(ep.metadata.extra["lateral_frames"] for ep in episodes))


STAGE = Stage(
    name=NAME,
    params=("suites", "augment", "actions", "features", "sim"),
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
