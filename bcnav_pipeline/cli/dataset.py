"""``bcnav dataset``: list, inspect, validate, export and push the project's datasets.

A dataset ``<name>`` is its folder under ``<root>/datasets`` (e.g. ``simple/planner_raw``) or a
path to a dataset folder. Exit codes: 0 ok, 2 bad usage or bad input (unknown dataset, invalid
dataset, offline, no token), 1 internal failure.
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import typer

from bcnav_pipeline.cli._common import EXIT_BAD_INPUT, RootOption, fail, handle_errors

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)

F = TypeVar("F", bound=Callable[..., Any])

NameArgument = typer.Argument(..., help="Dataset name under datasets/ (e.g. simple/planner_raw) or a path.")
JsonOption = typer.Option(False, "--json", help="Print machine-readable JSON.")


def _dataset_errors(func: F) -> F:
    """Bad input (ValueError, hub unavailable) -> exit 2; everything else -> handle_errors."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from bcnav_pipeline.data.hub import HubUnavailableError

        try:
            return func(*args, **kwargs)
        except (ValueError, HubUnavailableError) as exc:
            fail(str(exc), EXIT_BAD_INPUT)

    return handle_errors(wrapper)  # type: ignore[return-value]


def _project_root(root: Path | None) -> Path:
    from bcnav_pipeline.project import find_root

    return Path(root).resolve() if root is not None else find_root()


def _size(num_bytes: int) -> str:
    value = float(num_bytes)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024
    return f"{value:.1f} GiB"


def _counts(counts: dict[str, int]) -> str:
    return ", ".join(f"{k}:{v}" for k, v in counts.items()) or "-"


@app.command("list")
@_dataset_errors
def list_command(root: Path | None = RootOption, as_json: bool = JsonOption) -> None:
    """Every dataset under datasets/: path, episodes, frames, sources, size."""
    from bcnav_pipeline.data.catalog import DATASETS_DIR, list_datasets

    project_root = _project_root(root)
    rows = list_datasets(project_root)
    if as_json:
        typer.echo(
            json.dumps(
                [
                    {
                        "name": r.name,
                        "path": str(r.path),
                        "episodes": r.episodes,
                        "frames": r.frames,
                        "fps": r.fps,
                        "sources": r.sources,
                        "size_bytes": r.size_bytes,
                    }
                    for r in rows
                ],
                indent=2,
            )
        )
        return
    if not rows:
        typer.echo(f"no datasets under {project_root / DATASETS_DIR}")
        return
    header = ("dataset", "episodes", "frames", "fps", "sources", "size", "path")
    table = [header] + [
        (
            r.name,
            str(r.episodes),
            str(r.frames),
            str(r.fps),
            _counts(r.sources),
            _size(r.size_bytes),
            _relative(r.path, project_root),
        )
        for r in rows
    ]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    for row in table:
        typer.echo("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
    typer.echo(f"{len(rows)} dataset{'s' if len(rows) != 1 else ''} under {project_root / DATASETS_DIR}")


def _relative(path: Path, base: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path(base).resolve()))
    except ValueError:
        return str(path)


@app.command("info")
@_dataset_errors
def info_command(
    name: str = NameArgument, root: Path | None = RootOption, as_json: bool = JsonOption
) -> None:
    """Features with shapes and units, stats, per-source episode counts, provenance."""
    from bcnav_pipeline.data.catalog import describe, resolve_dataset

    project_root = _project_root(root)
    summary = describe(resolve_dataset(name, project_root), project_root)
    if as_json:
        typer.echo(json.dumps(summary, indent=2, default=str))
        return
    echo = typer.echo
    echo(f"dataset   {summary['name']}  ({summary['path']})")
    echo(
        f"format    LeRobot {summary['codebase_version']}, {summary['fps']} Hz, "
        f"{summary['episodes']} episodes, "
        f"{summary['frames']} frames, {_size(summary['size_bytes'])}"
    )
    echo(f"sources   {_counts(summary['sources'])}")
    echo(f"worlds    {_counts(summary['worlds'])}")
    echo(f"tasks     {_counts(summary['tasks'])}")
    if summary["episodes_without_metadata"]:
        echo(f"WARNING   {summary['episodes_without_metadata']} episodes have no bcnav metadata")
    echo("features (stats summarised over each feature's dimensions)")
    key_width = max(len(k) for k in summary["features"])
    for key, ft in summary["features"].items():
        stats = summary["stats"].get(key, {})
        numbers = "  ".join(f"{s}={stats[s]:.4g}" for s in ("min", "max", "mean", "std") if s in stats)
        echo(f"  {key.ljust(key_width)}  {ft['dtype']:<7} {tuple(ft['shape'])!s:<9} {ft['unit']}")
        if numbers:
            echo(f"  {'':{key_width}}  {numbers}")
    provenance = summary["provenance"]
    made_by = provenance.get("provenance") or {}
    run = summary["stage_run"]
    echo("provenance")
    echo(f"  stage       {made_by.get('stage') or run.get('stage') or 'unknown'}")
    echo(f"  git sha     {made_by.get('git_sha') or run.get('git_sha') or 'unknown'}")
    echo(f"  created     {provenance.get('created_at_utc') or run.get('ended_at') or 'unknown'}")
    echo(
        f"  versions    bcnav {provenance.get('bcnav_version', '?')}, "
        f"lerobot {provenance.get('lerobot_version', '?')}"
    )
    other = {k: v for k, v in made_by.items() if k not in ("stage", "git_sha")}
    if other:
        echo(f"  facts       {json.dumps(other, sort_keys=True)}")


@app.command("validate")
@_dataset_errors
def validate_command(
    path: str = typer.Argument(..., help="Dataset folder (or a name under datasets/)."),
    root: Path | None = RootOption,
    no_load: bool = typer.Option(False, "--no-load", help="Skip the LeRobotDataset loading check."),
) -> None:
    """Schema, contiguous indices, timestamps vs fps, stats vs recomputed, episode metadata."""
    from bcnav_pipeline.data.catalog import resolve_dataset
    from bcnav_pipeline.data.layout import INFO_FILE
    from bcnav_pipeline.data.validate import validate_dataset

    project_root = _project_root(root)
    folder = Path(path)
    if not (folder / INFO_FILE).is_file():
        if not folder.exists():
            folder = resolve_dataset(path, project_root)
        else:
            fail(f"{folder}: not a LeRobot dataset (no {INFO_FILE})", EXIT_BAD_INPUT)
    problems = validate_dataset(folder, load_check=not no_load)
    if problems:
        plural = "" if len(problems) == 1 else "s"
        typer.echo(f"{folder}: INVALID ({len(problems)} problem{plural})", err=True)
        for problem in problems:
            typer.echo(f"  - {problem}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT)
    typer.echo(f"{folder}: valid")


@app.command("push")
@_dataset_errors
def push_command(
    name: str = NameArgument,
    repo_id: str = typer.Option(..., "--repo-id", help="Hub repository, user/name."),
    private: bool = typer.Option(False, "--private", help="Create the repository as private."),
    branch: str | None = typer.Option(None, "--branch", help="Push to this branch (created if missing)."),
    root: Path | None = RootOption,
) -> None:
    """Push with LeRobot's push_to_hub (needs a token and a network; honours HF_ENDPOINT)."""
    from bcnav_pipeline.data.catalog import resolve_dataset
    from bcnav_pipeline.data.hub import check_repo_id, hub_readiness, push_dataset

    project_root = _project_root(root)
    folder = resolve_dataset(name, project_root)
    check_repo_id(repo_id)
    hub_readiness()  # fail fast, before the heavy imports
    result = push_dataset(folder, repo_id, private=private, branch=branch, project_root=project_root)
    typer.echo(f"pushed {name} to {result.url}")


@app.command("export")
@_dataset_errors
def export_command(
    name: str = NameArgument,
    out_dir: Path = typer.Argument(..., help="Empty or new folder for the hub-format copy."),
    repo_id: str | None = typer.Option(None, "--repo-id", help="Repo id in the card (default bcnav/<name>)."),
    root: Path | None = RootOption,
) -> None:
    """Write a hub-format copy (data, meta, README.md card) for a manual upload."""
    from bcnav_pipeline.data.catalog import dataset_name, resolve_dataset
    from bcnav_pipeline.data.hub import export_dataset

    project_root = _project_root(root)
    folder = resolve_dataset(name, project_root)
    repo = repo_id or "bcnav/" + (
        re.sub(r"[^A-Za-z0-9_.-]+", "_", dataset_name(folder, project_root)).strip("_.") or "dataset"
    )
    export_dataset(folder, out_dir, repo, project_root=project_root)
    typer.echo(f"exported {name} to {out_dir} (load with LeRobotDataset({repo!r}, root={str(out_dir)!r}))")


if __name__ == "__main__":
    app()
