"""Stage ingest_human_demos: human demonstrations -> ``human_raw`` and ``human_eval_raw``.

``ingest.source: scripted`` (default) first drives the scripted stand-in
(:mod:`bcnav_pipeline.demos.scripted`) and also keeps its pose logs under
``stages/ingest_human_demos/recordings/<suite>/`` in the raw layout (copy them into
``datasets/raw/<suite>/`` to ingest them as recordings). ``ingest.source: recordings`` reads
``<ingest.raw_dir>/<suite>/`` (layout: :mod:`bcnav_pipeline.demos.layout`). Every recording is
validated before anything is simulated; a bad one fails the stage naming the file and why.
"""

from __future__ import annotations

import functools
from pathlib import Path

from bcnav_pipeline.config import Params
from bcnav_pipeline.data.features import raw_features
from bcnav_pipeline.data.provenance import stage_provenance
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.demos.jobs import run_episode_job, run_script_job, script_jobs
from bcnav_pipeline.demos.layout import discover_recordings, read_recording
from bcnav_pipeline.demos.pose_log import write_pose_log
from bcnav_pipeline.demos.recording import Recording, RecordingError
from bcnav_pipeline.demos.scripted import ScriptedDemoError
from bcnav_pipeline.demos.suite import sort_and_validate
from bcnav_pipeline.parallel import JobRunner, release_worlds
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError

NAME = "ingest_human_demos"


def _recordings_dir(suite: str) -> str:
    return f"stages/{NAME}/recordings/{suite}"


def _inputs(params: Params) -> list[str]:
    if params.ingest.source == "recordings":
        return [f"{params.ingest.raw_dir}/{suite}" for suite in params.suites]
    return []


def _outputs(params: Params) -> list[str]:
    out = []
    for suite in params.suites:
        out += [f"datasets/{suite}/human_raw", f"datasets/{suite}/human_eval_raw"]
        if params.ingest.source == "scripted":
            out.append(_recordings_dir(suite))
    return out


def _scripted(ctx: StageContext, runner: JobRunner, suite_name: str) -> list[Recording]:
    p = ctx.params
    jobs = script_jobs(p.suites[suite_name], p)
    ctx.record_seed(f"scripted.{suite_name}", p.ingest.seed)
    recordings = []
    with ctx.progress(f"{suite_name}: scripted demos", total=len(jobs)) as bar:
        try:
            for rec in runner.imap(functools.partial(run_script_job, params=p), jobs):
                recordings.append(rec)
                bar.advance()
        except ScriptedDemoError as exc:
            raise StageInputError(str(exc)) from None
    folder = ctx.output_path(_recordings_dir(suite_name))
    for rec in recordings:
        write_pose_log(rec, folder / rec.origin)
    return recordings


def _real(ctx: StageContext, suite_name: str) -> list[Recording]:
    p = ctx.params
    folder = ctx.input_path(f"{p.ingest.raw_dir}/{suite_name}")
    num_beams, max_range_m = p.sim.lidar.num_beams, p.sim.lidar.max_range_m
    try:
        recs = [read_recording(item, num_beams, max_range_m)
                for item in discover_recordings(folder)]
    except RecordingError as exc:
        raise StageInputError(str(exc)) from None
    return [r.with_(origin=_relative(r.origin, ctx.root)) for r in recs]


def _relative(origin: str, root: Path) -> str:
    try:
        return str(Path(origin).resolve().relative_to(root.resolve()))
    except ValueError:
        return origin


def run(ctx: StageContext) -> None:
    """Validate, resample and re-simulate human demonstrations (scripted or recorded)."""
    release_worlds()  # this process's simulations start afresh, as in a new worker
    try:
        with JobRunner.from_params(ctx.params.parallel, ctx.params.ingest.workers) as runner:
            _run(ctx, runner)
    finally:
        release_worlds()


def _run(ctx: StageContext, runner: JobRunner) -> None:
    p = ctx.params
    fps = round(p.sim.control_rate_hz)
    features = raw_features(p.sim.lidar.num_beams)
    checked = {}
    for suite_name, suite in p.suites.items():  # every recording is checked before any work
        recs = (_scripted(ctx, runner, suite_name) if p.ingest.source == "scripted"
                else _real(ctx, suite_name))
        try:
            checked[suite_name] = sort_and_validate(recs, suite_name, suite, p)
        except RecordingError as exc:
            raise StageInputError(str(exc)) from None
    for suite_name, sorted_recs in checked.items():
        for kind, group in (("human", sorted_recs.human), ("eval", sorted_recs.eval)):
            name = "human_raw" if kind == "human" else "human_eval_raw"
            with ctx.progress(f"{suite_name}: {name}", total=len(group)) as bar:
                episodes = []
                for episode in runner.imap(functools.partial(run_episode_job, params=p), group):
                    episodes.append(episode)
                    bar.advance()
            summary = write_dataset(
                ctx.output_path(f"datasets/{suite_name}/{name}"), f"bcnav/{suite_name}_{name}",
                fps, features, episodes,
                provenance=stage_provenance(ctx, suite=suite_name, source=p.ingest.source),
            )
            ctx.record(f"{suite_name}.{name}.episodes", summary.num_episodes)
            ctx.record(f"{suite_name}.{name}.frames", summary.num_frames)
            ctx.record(f"{suite_name}.{name}.sources", summary.sources)


STAGE = Stage(
    name=NAME,
    params=("suites", "sim", "nav", "ingest", "segment.displacement_m"),
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
