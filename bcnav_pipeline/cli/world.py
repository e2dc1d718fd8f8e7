"""``bcnav world``: list the available worlds and draw one as a top-down map (PNG).

Exit codes: 0 ok, 2 bad input (unknown world, malformed or senseless world file, unreadable
dataset).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import typer

from bcnav_pipeline.cli._common import EXIT_BAD_INPUT, fail, handle_errors

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)

WorldArgument = typer.Argument(..., help="World name (see `bcnav world list`).")
OutOption = typer.Option(None, "--out", "-o", help="PNG to write (default: <world>.png).")
DatasetOption = typer.Option(
    None, "--dataset", "-d", help="Dataset folder whose trajectories to draw (repeatable)."
)
MaxTrajectoriesOption = typer.Option(
    50, "--max-trajectories", min=1, help="At most this many paths per method/source."
)
DpiOption = typer.Option(150, "--dpi", min=30, help="Resolution of the PNG.")


@app.command("list")
@handle_errors
def list_cmd() -> None:
    """List the worlds (built-in and BCNAV_WORLDS_PATH) with size, targets and tasks; a world
    that fails validation gets an error line instead (exit 2)."""
    from bcnav_pipeline.worlds import WorldFileError, load_world
    from bcnav_pipeline.worlds.loader import world_files

    broken = []
    for name, path in sorted(world_files().items()):
        try:
            world = load_world(name)
        except WorldFileError as exc:
            broken.append(str(exc))
            continue
        width, depth = world.size_xy_m
        human = len(world.tasks_of_kind("human"))
        evals = len(world.tasks_of_kind("eval"))
        typer.echo(
            f"{name:<14} {width:g} x {depth:g} m  {len(world.obstacles):>3} obstacles  "
            f"targets: {', '.join(world.target_labels)}  tasks: {human} human, {evals} eval  "
            f"({path})"
        )
    for message in broken:
        typer.echo(f"error: {message}", err=True)
    if broken:
        raise typer.Exit(EXIT_BAD_INPUT)


def dataset_trajectories(dataset: Path, world_name: str, limit: int) -> dict[str, list[np.ndarray]]:
    """(x, y) paths of a dataset's episodes in ``world_name``, grouped by method or source."""
    from bcnav_pipeline.constants import OBS_STATE
    from bcnav_pipeline.data import read_episodes

    groups: dict[str, list[np.ndarray]] = defaultdict(list)
    for episode in read_episodes(dataset, keys=[OBS_STATE]):
        meta = episode.metadata
        if meta.world != world_name:
            continue
        group = str(meta.extra.get("method") or meta.source)
        if len(groups[group]) < limit:
            groups[group].append(np.asarray(episode.frames[OBS_STATE])[:, :2])
    return dict(groups)


@app.command("show")
@handle_errors
def show_cmd(
    world: str = WorldArgument,
    out: Path = OutOption,
    dataset: list[Path] = DatasetOption,
    max_trajectories: int = MaxTrajectoriesOption,
    dpi: int = DpiOption,
) -> None:
    """Draw WORLD top-down: obstacles by label, tasks as start -> goal arrows, spawn regions,
    and the trajectories of --dataset episodes recorded in WORLD."""
    from bcnav_pipeline.viz import render_world_map
    from bcnav_pipeline.worlds import load_world

    model = load_world(world)
    trajectories: dict[str, list[np.ndarray]] = {}
    for path in dataset or []:
        if not path.exists():
            fail(f"{path}: no such dataset folder", EXIT_BAD_INPUT)
        try:
            found = dataset_trajectories(path, model.name, max_trajectories)
        except ValueError as exc:
            fail(str(exc), EXIT_BAD_INPUT)
        if not found:
            typer.echo(f"warning: {path}: no episodes in world {model.name}", err=True)
        for group, paths in found.items():
            trajectories.setdefault(group, []).extend(paths)
    fig = render_world_map(model, trajectories=trajectories or None)
    target = out if out is not None else Path(f"{model.name}.png")
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=dpi, bbox_inches="tight")
    count = sum(len(p) for p in trajectories.values())
    typer.echo(f"wrote {target} ({count} trajectories)")
