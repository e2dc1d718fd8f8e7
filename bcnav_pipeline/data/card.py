"""The dataset card (README.md) of a pushed or exported dataset: how the data was made.

Built on LeRobot's own card (``create_lerobot_dataset_card``: YAML header, ``info.json``
structure); bcnav adds a description with the sources, worlds, tasks, features with units,
the producing stage, its params and the git SHA.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from .catalog import describe

if TYPE_CHECKING:
    from huggingface_hub import DatasetCard

PAPER = (
    'Cèsar-Tondreau et al., "Improving Autonomous Robotic Navigation Using Imitation Learning", '
    "Frontiers in Robotics and AI, 2021"
)
CARD_TAGS = ["bcnav", "navigation", "imitation-learning", "behavior-cloning", "pybullet"]


def card_description(summary: dict[str, Any]) -> str:
    """Markdown: what is in the dataset and how it was made (from :func:`describe` output)."""
    provenance = summary.get("provenance") or {}
    made_by = dict(provenance.get("provenance") or {})
    run = summary.get("stage_run") or {}
    stage = made_by.get("stage") or run.get("stage") or "unknown"
    git_sha = made_by.get("git_sha") or run.get("git_sha") or "unknown"
    params = made_by.get("params") or run.get("params")
    dirty = made_by.get("git_dirty", run.get("git_dirty"))
    lines = [
        (
            f"`{summary['name']}`: a bcnav navigation dataset (LeRobot {summary.get('codebase_version')}), "
            f"{summary['episodes']} episodes, {summary['frames']} frames at {summary['fps']} Hz."
        ),
        "",
        "### How it was made",
        "",
        (
            f"- **Stage:** `{stage}` of the bcnav pipeline (behaviour cloning between the global and "
            "local planner, reproducing the paper below)."
        ),
        f"- **Sources:** {_counts(summary.get('sources'))}",
        f"- **Worlds:** {_counts(summary.get('worlds'))}",
        f"- **Tasks:** {_counts(summary.get('tasks'))}",
        f"- **Git SHA:** `{git_sha}`" + (" (uncommitted changes)" if dirty else ""),
        (
            f"- **bcnav version:** {provenance.get('bcnav_version', 'unknown')}; "
            f"**lerobot version:** {provenance.get('lerobot_version', 'unknown')}"
        ),
        f"- **Created:** {provenance.get('created_at_utc') or run.get('ended_at') or 'unknown'}",
    ]
    other = {k: v for k, v in made_by.items() if k not in ("stage", "git_sha", "git_dirty", "params")}
    if other:
        lines.append(f"- **Other facts:** `{json.dumps(other, sort_keys=True)}`")
    lines += [
        "",
        (
            "Every episode carries its metadata in `meta/episodes/*.parquet` (columns `bcnav/world`, "
            "`bcnav/task_id`, `bcnav/start` [x m, y m, yaw rad], `bcnav/goal` [x m, y m], `bcnav/seed`, "
            "`bcnav/source`, `bcnav/extra_json`); angles are radians, CCW positive, robot frame x forward."
        ),
        "",
        "### Features",
        "",
        "| key | dtype | shape | meaning / unit |",
        "|---|---|---|---|",
    ]
    for key, ft in summary["features"].items():
        lines.append(f"| `{key}` | {ft['dtype']} | {tuple(ft['shape'])} | {ft['unit']} |")
    lines += ["", "### Parameters", ""]
    if params:
        lines += ["```yaml", yaml.safe_dump(params, sort_keys=False).rstrip(), "```"]
    else:
        lines.append("Not recorded.")
    return "\n".join(lines)


def build_card(
    root: Path, repo_id: str, project_root: Path | None = None, license: str = "apache-2.0"
) -> DatasetCard:
    """LeRobot's dataset card for ``root`` with the bcnav description filled in."""
    from lerobot.datasets.io_utils import load_info
    from lerobot.datasets.utils import create_lerobot_dataset_card

    summary = describe(root, project_root)
    return create_lerobot_dataset_card(
        **card_arguments(summary, repo_id, license), dataset_info=load_info(Path(root))
    )


def card_arguments(summary: dict[str, Any], repo_id: str, license: str = "apache-2.0") -> dict[str, Any]:
    """Keyword arguments for ``create_lerobot_dataset_card`` / ``LeRobotDataset.push_to_hub``."""
    sources = sorted(summary.get("sources") or {})
    return {
        "tags": CARD_TAGS + [f"source-{s}" for s in sources],
        "license": license,
        "repo_id": repo_id,
        "dataset_description": card_description(summary),
        "paper": PAPER,
    }


def _counts(counts: dict[str, int] | None) -> str:
    if not counts:
        return "none recorded"
    return ", ".join(f"{name} ({n} episode{'s' if n != 1 else ''})" for name, n in counts.items())
