"""Stage ingest_human_demos: human demonstrations -> ``human_raw`` and ``human_eval_raw``.

``ingest.source: scripted`` (default) first drives the scripted stand-in
(:mod:`bcnav_pipeline.demos.scripted`) and also keeps its pose logs under
``stages/ingest_human_demos/recordings/<suite>/`` in the raw layout (copy them into
``datasets/raw/<suite>/`` to ingest them as recordings). ``ingest.source: recordings`` reads
``<ingest.raw_dir>/<suite>/`` (layout: :mod:`bcnav_pipeline.demos.layout`). Every recording is
validated before anything is simulated; a bad one fails the stage naming the file and why.

Units of reuse (``ctx.reuse``): per suite, the fine-tuning demos (``human_raw``) and the
held-out references (``human_eval_raw``), each with its scripted pose logs. A unit's params
leave out the other unit's count, so a change of ``ingest.demos_per_task`` (the
data-efficiency study) drives and re-simulates the fine-tuning demos only.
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
from bcnav_pipeline.worlds.loader import load_world

NAME = "ingest_human_demos"
#: The units of work of a suite: its fine-tuning demos and its held-out reference demos.
DATASETS = {"human": "human_raw", "eval": "human_eval_raw"}
_OTHER_KIND_COUNT = {"human": "eval_demos_per_task", "eval": "demos_per_task"}


def _recordings_dir(suite: str) -> str:
    return f"stages/{NAME}/recordings/{suite}"


def _suite_inputs(params: Params, suite_name: str) -> list[str]:
    return [f"{params.ingest.raw_dir}/{suite_name}"] if params.ingest.source == "recordings" else []


def _inputs(params: Params) -> list[str]:
    return [rel for suite_name in params.suites for rel in _suite_inputs(params, suite_name)]


def _outputs(params: Params) -> list[str]:
    out = []
    for suite in params.suites:
        out += [f"datasets/{suite}/human_raw", f"datasets/{suite}/human_eval_raw"]
        if params.ingest.source == "scripted":
            out.append(_recordings_dir(suite))
    return out


def _unit_outputs(params: Params, suite_name: str, kind: str) -> list[str]:
    """What one unit (suite x kind) writes: its dataset and, for scripted demos, the pose-log
    folder of each of its tasks."""
    outputs = [f"datasets/{suite_name}/{DATASETS[kind]}"]
    if params.ingest.source == "scripted":
        suite = params.suites[suite_name]
        worlds = dict.fromkeys([suite.train_world] if kind == "human"
                               else [suite.train_world, suite.test_world])
        for world_name in worlds:
            world = load_world(world_name, robot=params.sim.robot)
            outputs += [f"{_recordings_dir(suite_name)}/{world_name}/{task_id}"
                        for task_id in sorted(world.tasks_of_kind(kind))]
    return outputs


def _unit_params(ctx: StageContext, kind: str) -> dict:
    """The stage's params less the count of the other kind's demos (the study varies
    ``ingest.demos_per_task``; the held-out references do not depend on it)."""
    data = ctx.params_slice()
    data["ingest"] = {k: v for k, v in data["ingest"].items() if k != _OTHER_KIND_COUNT[kind]}
    return data


def _provenance(ctx: StageContext, suite_name: str, kind: str) -> dict:
    """The stage's provenance with the unit's params (a reused unit's data holds no count it
    does not depend on)."""
    return {**stage_provenance(ctx, suite=suite_name, source=ctx.params.ingest.source),
            "params": _unit_params(ctx, kind)}


def _scripted(ctx: StageContext, runner: JobRunner, suite_name: str,
              kinds: tuple[str, ...]) -> list[Recording]:
    p = ctx.params
    jobs = script_jobs(p.suites[suite_name], p, kinds)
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
        inputs = {rel: ctx.input_hash(rel) for rel in _suite_inputs(p, suite_name)}
        kinds = tuple(
            kind for kind in DATASETS
            if not ctx.reuse(f"{suite_name}/{kind}",
                             {"params": _unit_params(ctx, kind), "inputs": inputs},
                             _unit_outputs(p, suite_name, kind)))
        if not kinds:
            continue
        recs = (_scripted(ctx, runner, suite_name, kinds) if p.ingest.source == "scripted"
                else _real(ctx, suite_name))
        try:
            checked[suite_name] = (kinds, sort_and_validate(recs, suite_name, suite, p, kinds))
        except RecordingError as exc:
            raise StageInputError(str(exc)) from None
    for suite_name, (kinds, sorted_recs) in checked.items():
        for kind in kinds:
            name = DATASETS[kind]
            group = sorted_recs.human if kind == "human" else sorted_recs.eval
            with ctx.progress(f"{suite_name}: {name}", total=len(group)) as bar:
                episodes = []
                for episode in runner.imap(functools.partial(run_episode_job, params=p), group):
                    episodes.append(episode)
                    bar.advance()
            summary = write_dataset(
                ctx.output_path(f"datasets/{suite_name}/{name}"), f"bcnav/{suite_name}_{name}",
                fps, features, episodes,
                provenance=_provenance(ctx, suite_name, kind),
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
