"""``bcnav demos``: record, script and check human demonstrations.

Recordings are written in the raw layout (``<out>/<world>/<task>/<name>``), so ``--out
datasets/raw/<suite>`` puts them where ``ingest.source: recordings`` reads them.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import typer

from bcnav_pipeline.cli._common import (
    ParamsOption,
    RootOption,
    SetOption,
    fail,
    handle_errors,
    open_project_from_options,
)

app = typer.Typer(help="Record, script and check human demonstrations.", no_args_is_help=True)

WorldOption = typer.Option(..., "--world", help="World name (bcnav world list).")
TaskOption = typer.Option(..., "--task", help="Task id of that world.")
OutOption = typer.Option(..., "--out", help="Folder of the raw layout to write into.")
KeysOption = typer.Option(
    None, "--keys", help="Headless: a JSON key script [[frames, \"keys\"], ...] instead of the "
    "keyboard (keys: w a s d + - q, ^ v < > arrows, space)."
)
DatasetOption = typer.Option(
    None, "--dataset", help="Also write the drive as a one-episode LeRobot raw dataset here."
)
RecordingArgument = typer.Argument(
    ..., help="A recording: .csv, .parquet, .bag or a ROS 2 bag folder."
)


def _params(root: Path | None, params: list[Path] | None, sets: list[str] | None):
    """The project's params, or the schema defaults outside a project."""
    from bcnav_pipeline.config import Params, load_params

    try:
        return open_project_from_options(root, params, sets).params
    except FileNotFoundError:
        return load_params(list(params or []), list(sets or [])) if (params or sets) else Params()


def _task(world_name: str, task_id: str):
    from bcnav_pipeline.worlds.loader import load_world

    world = load_world(world_name)
    if task_id not in world.tasks:
        fail(f"world {world_name!r} has no task {task_id!r} (tasks: {', '.join(world.tasks)})")
    return world, world.tasks[task_id]


def _read_key_script(path: Path) -> list[tuple[int, str]]:
    try:
        data = json.loads(Path(path).read_text())
        return [(int(frames), str(keys)) for frames, keys in data]
    except (OSError, ValueError, TypeError) as exc:
        fail(f"{path}: expected a JSON list of [frames, \"keys\"] pairs: {exc}")
        raise  # unreachable


@app.command("teleop")
@handle_errors
def teleop(
    world: str = WorldOption,
    task: str = TaskOption,
    out: Path = OutOption,
    keys: Path | None = KeysOption,
    name: str | None = typer.Option(None, "--name", help="File name stem (default: UTC time)."),
    max_duration_s: float = typer.Option(600.0, "--max-duration", help="Stop after [s]."),
    dataset: Path | None = DatasetOption,
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Drive the robot with the keyboard in the pybullet GUI and record the drive."""
    from bcnav_pipeline.demos.layout import TELEOP_SUFFIX
    from bcnav_pipeline.demos.pose_log import write_pose_log
    from bcnav_pipeline.demos.teleop import ScriptedKeys, teleop_session
    from bcnav_pipeline.sim import Simulation

    p = _params(root, params, sets)
    world_model, task_model = _task(world, task)
    viewer = None
    if keys is not None:
        source = ScriptedKeys(_read_key_script(keys))
    else:
        from bcnav_pipeline.sim.teleop_gui import PybulletViewer

        viewer = PybulletViewer(world_model, p.sim.robot)
        source = viewer
    stem = name or dt.datetime.now(dt.UTC).strftime("teleop_%Y%m%dT%H%M%SZ")
    path = Path(out) / world / task / f"{stem}{TELEOP_SUFFIX}"
    try:
        with Simulation(world_model, p.sim, 0) as sim:
            rec = teleop_session(
                sim, source, (*task_model.start_xy_m, task_model.start_yaw_rad),
                task_model.goal_xy_m, world=world, task_id=task, robot=p.sim.robot,
                control_rate_hz=p.sim.control_rate_hz,
                goal_tolerance_m=p.ingest.scripted.goal_tolerance_m,
                max_duration_s=max_duration_s, realtime=viewer is not None,
                on_step=viewer.show if viewer is not None else None, origin=str(path),
            )
    finally:
        if viewer is not None:
            viewer.close()
    write_pose_log(rec, path)
    typer.echo(f"recorded {len(rec)} samples ({rec.duration_s:.1f} s, ended by "
               f"{rec.extra['ended_by']}) to {path}")
    _report_check(rec, p)
    if dataset is not None:
        _write_raw_episode(rec, world_model, p, dataset)


def _write_raw_episode(rec, world_model, p, dataset: Path) -> None:
    """The recording as a one-episode raw LeRobot dataset (as ingestion would make it)."""
    from bcnav_pipeline.data.features import raw_features
    from bcnav_pipeline.data.writer import write_dataset
    from bcnav_pipeline.demos.ingest import recording_to_episode
    from bcnav_pipeline.sim import Simulation

    with Simulation(world_model, p.sim, 0) as sim:
        episode = recording_to_episode(rec, world_model, sim, p.sim.control_rate_hz)
    summary = write_dataset(Path(dataset), f"local/{Path(dataset).name}",
                            round(p.sim.control_rate_hz), raw_features(p.sim.lidar.num_beams),
                            [episode], provenance={"command": "bcnav demos teleop"})
    typer.echo(f"wrote {summary.num_frames} frames to {dataset}")


@app.command("script")
@handle_errors
def script(
    world: str = WorldOption,
    task: str = TaskOption,
    out: Path = OutOption,
    count: int = typer.Option(4, "--count", min=1, help="Demonstrations to script."),
    seed: int = typer.Option(0, "--seed", help="Base seed (demo k uses the stage's rule)."),
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Write scripted stand-in demonstrations as CSV pose logs."""
    from bcnav_pipeline.demos.jobs import ScriptJob, demo_seed, run_script_job
    from bcnav_pipeline.demos.pose_log import write_pose_log
    from bcnav_pipeline.demos.scripted import ScriptedDemoError

    p = _params(root, params, sets)
    _task(world, task)
    for k in range(count):
        job = ScriptJob(world, task, k, demo_seed(seed, world, task, k))
        try:
            rec = run_script_job(job, p)
        except ScriptedDemoError as exc:
            fail(str(exc))
        path = write_pose_log(rec, Path(out) / rec.origin)
        typer.echo(f"{path}: {len(rec)} samples, {rec.duration_s:.1f} s, seed {rec.seed}")


@app.command("check")
@handle_errors
def check(
    path: Path = RecordingArgument,
    world: str = WorldOption,
    task: str = TaskOption,
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Validate one recording as the ingest stage would; exit 2 naming the problem."""
    from bcnav_pipeline.demos.layout import RecordingFile, read_recording, recording_format

    p = _params(root, params, sets)
    _task(world, task)
    fmt = recording_format(Path(path))
    if fmt is None:
        fail(f"{path}: not a recording (expected .csv, .parquet, .bag or a ROS 2 bag folder)")
    from bcnav_pipeline.demos.recording import RecordingError

    try:
        rec = read_recording(RecordingFile(Path(path), world, task, fmt),
                             p.sim.lidar.num_beams, p.sim.lidar.max_range_m)
    except RecordingError as exc:
        fail(str(exc))
    _report_check(rec, p)


def _report_check(rec, p) -> None:
    import numpy as np

    from bcnav_pipeline.demos.recording import RecordingError
    from bcnav_pipeline.demos.validate import validate_recording
    from bcnav_pipeline.transforms.segment import cut_by_displacement
    from bcnav_pipeline.worlds.loader import load_world

    try:
        validate_recording(rec, load_world(rec.world), max_speed_mps=p.ingest.max_speed_mps,
                           max_jump_m=p.ingest.max_jump_m,
                           displacement_m=p.segment.displacement_m)
    except RecordingError as exc:
        fail(str(exc))
    xy = np.stack([rec.x_m, rec.y_m], axis=1)
    starts, _, _ = cut_by_displacement(xy, p.segment.displacement_m)
    length_m = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    typer.echo(f"ok: {rec.world}/{rec.task_id}, {len(rec)} samples, {rec.duration_s:.1f} s, "
               f"{length_m:.1f} m driven, {len(starts)} segments of "
               f"{p.segment.displacement_m:g} m")


@app.command("layout")
def layout() -> None:
    """Explain the folder layout of real recordings."""
    from bcnav_pipeline.demos import layout as layout_module

    typer.echo((layout_module.__doc__ or "").strip())
