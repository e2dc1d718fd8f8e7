"""Stage augment: ``*_segments`` -> ``*_train`` (paper §4.2.1, §3.1).

Every decision sample becomes three training samples, main, +45 deg and -45 deg corrective
frames, each with m-stacked features (the corrective state on top of the m-1 preceding
main-frame states, zeros before the episode start; :mod:`bcnav_pipeline.transforms.augment`).
``augment.enabled: false`` keeps only the main frames (an ablation). Each (suite, kind) dataset
is a unit of work: unchanged ones are carried over (:meth:`StageContext.reuse`).
"""

from __future__ import annotations

from bcnav_pipeline.config import Params
from bcnav_pipeline.data.features import train_features
from bcnav_pipeline.data.provenance import stage_provenance
from bcnav_pipeline.data.reader import read_episodes
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.stages.segment import DECISION_FPS, KINDS
from bcnav_pipeline.transforms.episodes import augment_episodes

NAME = "augment"


def _inputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_segments" for suite in params.suites for kind in KINDS]


def _outputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_train" for suite in params.suites for kind in KINDS]


def run(ctx: StageContext) -> None:
    """Add corrective frames and stack states."""
    p = ctx.params
    m, bins = p.features.stack_size, p.features.bearing_bins
    features = train_features(m, bins, p.sim.lidar.num_beams)
    shared = ctx.params_slice()  # all of it: the provenance written into the data holds it
    for suite in p.suites:
        for kind in KINDS:
            rel_src, rel_out = f"datasets/{suite}/{kind}_segments", f"datasets/{suite}/{kind}_train"
            unit = {"params": shared, "inputs": {rel_src: ctx.input_hash(rel_src)}}
            if ctx.reuse(f"{suite}/{kind}", unit, [rel_out]):
                continue
            src = ctx.input_path(rel_src)
            try:
                episodes = augment_episodes(
                    read_episodes(src), p.actions, m, bins, p.augment.rotation_deg,
                    p.augment.enabled,
                )
            except ValueError as exc:
                raise StageInputError(f"{src}: {exc}") from None
            summary = write_dataset(
                ctx.output_path(rel_out), f"bcnav/{suite}_{kind}_train",
                DECISION_FPS, features, episodes,
                provenance=stage_provenance(ctx, suite=suite, kind=kind,
                                            rotation_deg=p.augment.rotation_deg,
                                            corrective=p.augment.enabled, stack_size=m),
            )
            ctx.record(f"{suite}.{kind}.episodes", summary.num_episodes)
            ctx.record(f"{suite}.{kind}.samples", summary.num_frames)


STAGE = Stage(
    name=NAME,
    params=("suites", "augment", "actions", "features", "sim.lidar.num_beams"),
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
