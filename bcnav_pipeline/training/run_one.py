"""One training run: a method, a table and a folder (or a :class:`~.plan.TrainJob`) -> a
checkpoint and its log.

The output folder is itself a checkpoint (see :mod:`.checkpoint`) plus ``log.csv`` (one row per
epoch: losses, accuracy or MAE, samples). Its bytes are a function of the data, the settings
and the seed: wall-clock time goes to :func:`summary` (the stage's ``run.json``), and the init
checkpoint is named by ``init_label``, not by where it lies on this machine. Re-running on a folder that holds a resumable
checkpoint of the same method and settings continues after its last saved epoch.
:func:`run_job` is the work unit that :mod:`.run_phase` fans out.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from bcnav_pipeline import portability
from bcnav_pipeline.constants import (
    ACTION,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
    RAW_EPISODE_INDEX_KEY,
    SEGMENT_PHASE_KEY,
)
from bcnav_pipeline.parallel import report_progress
from bcnav_pipeline.policies import PolicyConfig, get_method
from bcnav_pipeline.policies.policy import Policy, compute_stats, default_config, make_policy
from bcnav_pipeline.training.checkpoint import (
    CheckpointError,
    _atomic_write_bytes,
    load_checkpoint,
    load_training_state,
    read_checkpoint_config,
    save_checkpoint,
)
from bcnav_pipeline.training.data import (
    FrameTable,
    PhaseChoice,
    TrainingDataError,
    add_control_stacks,
    split_by_episode,
    table_from_frames,
)
from bcnav_pipeline.training.loop import EpochRecord, LoopSettings, fit, make_optimizer
from bcnav_pipeline.training.mirror import with_mirror_images
from bcnav_pipeline.training.plan import TrainJob

if TYPE_CHECKING:
    from bcnav_pipeline.data.episode import Episode

logger = logging.getLogger(__name__)

LOG_FILE = "log.csv"
DECISION_KEYS = [OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK, OBS_DISTANCE_STACK, ACTION]
CONTROL_KEYS = [OBS_LIDAR, OBS_SEMANTIC, OBS_GOAL, ACTION]


@dataclasses.dataclass
class RunResult:
    policy: Policy
    records: list[EpochRecord]
    train_rows: int
    validation_rows: int
    resumed_from_epoch: int


def prepare_table(method: str, config: PolicyConfig, table: FrameTable) -> FrameTable:
    """Method-specific derived columns (control-frame stacks for stacked control-rate models)."""
    spec = get_method(method)
    stack_size = config.frames_stacked()
    if spec.data_rate == "control" and stack_size:
        return add_control_stacks(table, stack_size)
    return table


def write_log(path: Path, rows: list[dict[str, float | int | None]]) -> None:
    """All epoch rows as CSV (columns: union of the rows' keys, in first-seen order)."""
    fields: list[str] = []
    for row in rows:
        fields += [k for k in row if k not in fields]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    _atomic_write_bytes(path, buffer.getvalue().encode())


def read_log(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _resume_point(out_dir: Path, method: str, settings: LoopSettings, mirror: bool) -> dict | None:
    try:
        meta = read_checkpoint_config(out_dir)
    except CheckpointError:
        return None
    state = load_training_state(out_dir)
    extra = meta.get("extra") or {}
    if state is None or meta.get("method") != method:
        return None
    saved = extra.get("settings", {})
    same = all(
        saved.get(k) == getattr(settings, k)
        for k in ("batch_size", "learning_rate", "seed", "max_samples_per_epoch")
    )
    same = same and bool(extra.get("mirrored", False)) == mirror
    if not same or state["epochs_done"] != meta.get("epochs_done"):
        logger.warning("%s: checkpoint does not match this run; training from scratch", out_dir)
        return None
    return state


def train_method(
    method: str,
    table: FrameTable,
    settings: LoopSettings,
    out_dir: Path,
    *,
    config: PolicyConfig | None = None,
    init_checkpoint: Path | None = None,
    validation_fraction: float = 0.0,
    checkpoint_every: int = 1,
    resume: bool = True,
    on_epoch: Callable[[EpochRecord], None] | None = None,
    init_label: str | None = None,
    mirror: bool = False,
) -> RunResult:
    """Train ``method`` on ``table`` and write the checkpoint and log into ``out_dir``.

    With ``init_checkpoint`` (fine-tuning) the weights, config and dataset stats come from that
    checkpoint (the stats stay those the weights were trained with); otherwise ``config``
    (default: the method's defaults) and stats computed on the training rows are used.
    Weights are initialised after ``torch.manual_seed(settings.seed)``; the optimizer starts
    fresh (a fine-tuning run does not inherit the pretraining Adam moments).

    Resuming (``resume=True``): if ``out_dir`` already holds a checkpoint of ``method`` with a
    training state, ``log.csv`` and the same batch size, learning rate, seed and per-epoch cap,
    training continues after its last saved epoch (``settings.epochs`` may be larger than
    before) and ends with exactly the weights of an uninterrupted run. The caller must pass
    the same data; that is not checked.

    ``init_label`` names ``init_checkpoint`` in the saved config (``extra.initialised_from``),
    e.g. its project-relative path; default: the checkpoint folder's name.

    ``mirror``: the training rows (not the validation rows) are followed by their left-right
    mirror images (:mod:`bcnav_pipeline.training.mirror`).
    """
    out_dir = Path(out_dir)
    spec = get_method(method)
    init = None
    if init_checkpoint is not None:
        init = load_checkpoint(init_checkpoint, expected_method=spec.init_from)
        config = init.config
    config = config if config is not None else default_config(method)
    table = prepare_table(method, config, table)
    train_rows, val_rows = split_by_episode(table.demonstrations, validation_fraction, settings.seed)
    train_table = table.select(train_rows)
    if mirror:
        decision = spec.data_rate == "decision"
        train_table = with_mirror_images(train_table, config.num_classes if decision else None)
    phases = PhaseChoice.of(train_table)
    stats = init.stats if init is not None else compute_stats(method, config, train_table.columns)

    torch.manual_seed(settings.seed)
    policy = make_policy(method, config, stats)
    if init is not None:
        policy.model.load_state_dict(init.model.state_dict())
    processor = policy.processor
    train = (processor.inputs(train_table.columns), processor.targets(train_table.columns))
    validation = None
    if len(val_rows):
        val_table = table.select(val_rows)
        validation = (processor.inputs(val_table.columns), processor.targets(val_table.columns))

    optimizer = make_optimizer(policy, settings.learning_rate)
    start_epoch = 0
    rows: list[dict[str, float | int | None]] = []
    state = _resume_point(out_dir, method, settings, mirror) if resume else None
    if state is not None and (out_dir / LOG_FILE).is_file():
        saved = load_checkpoint(out_dir, expected_method=method)
        policy.model.load_state_dict(saved.model.state_dict())
        optimizer.load_state_dict(state["optimizer"])
        start_epoch = int(state["epochs_done"])
        rows = [_parse_row(r) for r in read_log(out_dir / LOG_FILE)][:start_epoch]
        logger.info("%s: resuming %s after epoch %d", out_dir, method, start_epoch)

    extra = {
        "settings": dataclasses.asdict(settings),
        "train_rows": len(train_table),
        "validation_rows": len(val_rows),
        "mirrored": mirror,
        "initialised_from": (init_label or Path(init_checkpoint).name) if init_checkpoint else None,
    }

    def after_epoch(record: EpochRecord, opt: torch.optim.Optimizer) -> None:
        rows.append(record.as_row())
        last = record.epoch == settings.epochs
        if last or record.epoch % checkpoint_every == 0:
            write_log(out_dir / LOG_FILE, rows)
            save_checkpoint(out_dir, policy, epochs_done=record.epoch, optimizer=opt, extra=extra)
        if on_epoch is not None:
            on_epoch(record)

    out_dir.mkdir(parents=True, exist_ok=True)
    records = fit(
        policy,
        train,
        settings,
        validation=validation,
        metrics=processor.metrics,
        optimizer=optimizer,
        start_epoch=start_epoch,
        on_epoch_end=after_epoch,
        phases=phases,
    )
    if start_epoch >= settings.epochs:  # nothing left to do: keep files as they are
        logger.info("%s: already trained for %d epochs", out_dir, start_epoch)
    policy.eval()
    return RunResult(policy, records, len(train_table), len(val_rows), start_epoch)


def _parse_row(row: dict[str, str]) -> dict[str, float | int | None]:
    out: dict[str, float | int | None] = {}
    for key, value in row.items():
        if value in ("", "None"):
            out[key] = None
        elif key in ("epoch", "samples"):
            out[key] = int(value)
        else:
            out[key] = float(value)
    return out


def summary(result: RunResult) -> dict:
    """JSON-able facts of a run for ``run.json``."""
    last = result.records[-1].as_row() if result.records else {}
    return json.loads(
        json.dumps(
            {
                "train_rows": result.train_rows,
                "validation_rows": result.validation_rows,
                "resumed_from_epoch": result.resumed_from_epoch,
                "last_epoch": last,
                "train_seconds": round(sum(r.seconds for r in result.records), 3),
            }
        )
    )


def demonstration_of(episodes: list[Episode]) -> list[int] | None:
    """The source demonstration of each episode where the episodes are segmentation phases
    (``extra["segment_phase"]``, from the ``segment`` stage), else ``None``."""
    extras = [episode.metadata.extra for episode in episodes]
    if not extras or any(SEGMENT_PHASE_KEY not in extra for extra in extras):
        return None
    for index, extra in enumerate(extras):
        if not isinstance(extra.get(RAW_EPISODE_INDEX_KEY), int):
            raise TrainingDataError(f"episode {index}: a segmentation phase needs an integer "
                                    f"{RAW_EPISODE_INDEX_KEY!r} in its metadata, got "
                                    f"{extra.get(RAW_EPISODE_INDEX_KEY)!r}")
    return [extra[RAW_EPISODE_INDEX_KEY] for extra in extras]


def load_table(data_root: Path, method: str) -> FrameTable:
    """The columns ``method`` trains on, read once from a LeRobot dataset folder."""
    from bcnav_pipeline.data import read_episodes

    keys = DECISION_KEYS if get_method(method).data_rate == "decision" else CONTROL_KEYS
    try:
        episodes = read_episodes(Path(data_root), keys=keys)
        return table_from_frames((episode.frames for episode in episodes), demonstration_of(episodes))
    except (ValueError, OSError) as exc:
        raise TrainingDataError(f"{data_root}: {exc}") from exc


def run_job(job: TrainJob, table: FrameTable | None = None) -> dict[str, Any]:
    """Run ``job`` (reading its data unless ``table`` is given) in this process with
    ``job.num_threads`` torch threads; returns its summary. Each finished epoch is reported as
    one unit of progress (:func:`bcnav_pipeline.parallel.report_progress`)."""
    portability.require()
    torch.set_num_threads(job.num_threads)
    if table is None:
        table = load_table(job.data_root, job.method)
    config = None
    if job.config is not None:
        config = get_method(job.method).config_cls().from_dict(job.config)
    result = train_method(
        job.method,
        table,
        job.settings,
        job.out_dir,
        config=config,
        init_checkpoint=job.init_checkpoint,
        init_label=job.init_label,
        validation_fraction=job.validation_fraction,
        checkpoint_every=job.checkpoint_every,
        on_epoch=lambda record: report_progress(1),
        mirror=job.mirror,
    )
    return {"suite": job.suite, "method": job.method, "seed": job.seed, **summary(result)}


def run_job_on_table(job_and_table: tuple[TrainJob, FrameTable | None]) -> dict[str, Any]:
    """:func:`run_job` of a ``(job, in-memory table)`` pair (one picklable argument, for
    fanning out jobs whose data are not in files)."""
    job, table = job_and_table
    return run_job(job, table)
