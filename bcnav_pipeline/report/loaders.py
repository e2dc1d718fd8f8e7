"""Reading what the report shows from a project folder (the I/O half of the report; the
algorithm half, :mod:`bcnav_pipeline.report.build`, never touches files).

Problems with an input raise ``ValueError`` naming the file and the problem.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from bcnav_pipeline.config import Params

logger = logging.getLogger(__name__)

DATASET_NAMES = ("planner_raw", "human_raw", "human_eval_raw", "planner_segments",
                 "human_segments", "planner_train", "human_train", "eval_rollouts")


def dataset_summaries(root: Path, suites: list[str]) -> list[dict[str, Any]]:
    """One row per LeRobot dataset under ``datasets/<suite>/``: episodes, frames, fps and the
    making stage (from ``meta/bcnav.json``). Missing datasets are left out."""
    from bcnav_pipeline.data.reader import read_info, read_provenance

    rows = []
    for suite in suites:
        for name in DATASET_NAMES:
            path = Path(root) / "datasets" / suite / name
            if not (path / "meta" / "info.json").is_file():
                continue
            try:
                info = read_info(path)
                prov = read_provenance(path)
            except ValueError as exc:
                logger.warning("dataset summary skipped: %s", exc)
                continue
            rows.append({
                "suite": suite,
                "dataset": name,
                "episodes": int(info.get("total_episodes", 0)),
                "frames": int(info.get("total_frames", 0)),
                "fps": info.get("fps"),
                "stage": str((prov.get("provenance") or {}).get("stage", prov.get("stage", ""))),
                "sources": ", ".join(f"{k}: {v}" for k, v in sorted(
                    (prov.get("sources") or {}).items())),
            })
    return rows


def stage_runs(root: Path, exclude: tuple[str, ...] = ("report",)) -> dict[str, dict[str, Any]]:
    """Stage name -> ``stages/<stage>/run.json`` for every stage that has run, in the order
    they last started."""
    found = []
    for path in sorted((Path(root) / "stages").glob("*/run.json")):
        name = path.parent.name
        if name in exclude:
            continue
        try:
            found.append((name, json.loads(path.read_text())))
        except json.JSONDecodeError:
            logger.warning("%s: not valid JSON; left out of the report", path)
    found.sort(key=lambda item: (str(item[1].get("started_at", "")), item[0]))
    return dict(found)


def protocol(params: Params) -> dict[str, Any]:
    """The evaluation protocol facts the report states."""
    ev = params.evaluate
    return {
        "success_radius_m": ev.success_radius_m,
        "max_decisions": ev.max_decisions,
        "decision_time_s": ev.decision_time_s,
        "baseline_time_budget_s": ev.max_decisions * ev.decision_time_s,
        "trials_per_task": ev.trials_per_task,
        "training_seeds": list(params.train.seeds),
        "evaluation_seed": ev.seed,
        "start_jitter_m": ev.start_jitter_m,
        "lidar_noise_std_m": ev.lidar_noise_std_m,
        "finetune_mirror": params.train.finetune.mirror,
        "segment_all_phases": params.segment.all_phases,
        "augment_lateral_shift_m": params.augment.lateral_shift_m,
    }


def provenance(
    git_sha: str | None, git_dirty: bool | None, packages: dict[str, str | None]
) -> dict[str, Any]:
    """The report's provenance block from the run's git SHA, dirty flag and package versions."""
    return {
        "git_sha": git_sha or "unknown (not a git checkout or no commit)",
        "git_dirty": git_dirty,
        "packages": {k: v or "not installed" for k, v in packages.items()},
    }
