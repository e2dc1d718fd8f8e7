"""Stage segment: control-rate ``*_raw`` -> decision-rate ``*_segments`` (paper §3.4.1-2).

Planner episodes give one sample per recorded decision; human episodes one sample per
``segment.displacement_m`` (2.0 m) segment, labelled with the most similar waypoint class
(:mod:`bcnav_pipeline.transforms.segment`). Tails shorter than the displacement are dropped and
counted in ``run.json``. One frame per decision; frame k of an episode is decision k.

``segment.all_phases`` (default on; not in the paper): the paper cuts a demonstration from its
first frame, so which of its states become samples depends on where the recording happened to
start, and only one frame per segment is used. Every start frame up to the first cut gives an
equally valid segmentation by the same rule; each becomes its own decision episode
(``extra["segment_phase"]``), and training draws one of them per demonstration each epoch
(:class:`bcnav_pipeline.training.data.PhaseChoice`), so an epoch is still one pass over the
demonstrations with the paper's number of samples and optimizer steps.

Each (suite, kind) dataset is a unit of work (:meth:`StageContext.reuse`): when only the human
recordings change (say, the data-efficiency study's demo counts), the planner segments are
carried over, not recomputed.
"""

from __future__ import annotations

from bcnav_pipeline.config import Params
from bcnav_pipeline.data.features import decision_features
from bcnav_pipeline.data.provenance import stage_provenance
from bcnav_pipeline.data.reader import read_episodes
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.transforms.episodes import segment_human_episodes, segment_planner_episodes

NAME = "segment"
KINDS = ("planner", "human")
#: Nominal LeRobot frame rate of decision-rate datasets: one frame per decision.
DECISION_FPS = 1


def _inputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_raw" for suite in params.suites for kind in KINDS]


def _outputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/{kind}_segments" for suite in params.suites for kind in KINDS]


def run(ctx: StageContext) -> None:
    """Cut raw episodes into one sample per decision."""
    p = ctx.params
    features = decision_features(p.sim.lidar.num_beams)
    shared = ctx.params_slice()  # all of it: the provenance written into the data holds it
    for suite in p.suites:
        for kind in KINDS:
            rel_src, rel_out = f"datasets/{suite}/{kind}_raw", f"datasets/{suite}/{kind}_segments"
            unit = {"params": shared, "inputs": {rel_src: ctx.input_hash(rel_src)}}
            if ctx.reuse(f"{suite}/{kind}", unit, [rel_out]):
                continue
            src = ctx.input_path(rel_src)
            try:
                episodes = read_episodes(src)
                result = (segment_planner_episodes(episodes) if kind == "planner" else
                          segment_human_episodes(episodes, p.segment.displacement_m, p.actions,
                                                 p.segment.all_phases))
            except ValueError as exc:
                raise StageInputError(f"{src}: {exc}") from None
            if not result.episodes:
                raise StageInputError(f"{src}: no episode gives a single decision sample")
            summary = write_dataset(
                ctx.output_path(rel_out),
                f"bcnav/{suite}_{kind}_segments", DECISION_FPS, features, result.episodes,
                provenance=stage_provenance(ctx, suite=suite, kind=kind,
                                            displacement_m=p.segment.displacement_m),
            )
            prefix = f"{suite}.{kind}"
            ctx.record(f"{prefix}.episodes", summary.num_episodes)
            ctx.record(f"{prefix}.decisions", result.decisions)
            ctx.record(f"{prefix}.samples", result.samples)
            ctx.record(f"{prefix}.tails_dropped", result.tails_dropped)
            ctx.record(f"{prefix}.tail_frames_dropped", result.tail_frames_dropped)
            ctx.record(f"{prefix}.episodes_without_decision", result.episodes_without_decision)


STAGE = Stage(
    name=NAME,
    params=("suites", "segment", "actions", "sim.lidar.num_beams"),
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
