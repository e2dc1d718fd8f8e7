"""Dataset-writer benchmark: frames/s and episodes/s of :func:`bcnav_pipeline.data.write_dataset`
on synthetic evaluation-rollout episodes (``ROLLOUT_FEATURES``: 3-float state, 2-float action).

Usage::

    python -m bcnav_pipeline.benchmarks.data                      # 2,100 episodes, ~1.27 M frames
    python -m bcnav_pipeline.benchmarks.data --episodes 300 --repeats 3
    python -m bcnav_pipeline.benchmarks.data --lengths-from /tmp/paper/stages/evaluate/simple/trials.parquet
    bcnav bench data --writers batched

Episode lengths are drawn like the paper-scale evaluation's (``time_s * 10 + 1`` frames of
``trials.parquet``: median 259 frames, 10 % above ~1,450, 1.6 % at the 4,001-frame time-out)
from :data:`ROLLOUT_LENGTH_PERCENTILES`, or taken from a ``trials.parquet`` with
``--lengths-from``. Tasks and metadata look like ``rollout_episode``'s (42 task strings:
world/task/method). Every writer is timed ``--repeats`` times, alternating writers within a
repeat so that load on a shared machine hits them alike; the table shows medians and the
ratio to the first writer. ``batched`` is the default writer, ``lerobot`` LeRobot's
``save_episode`` called once per episode (the reference the batched writer must match).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

#: Episode lengths [frames] at the 0, 5, ..., 100th percentile of the paper-scale evaluation
#: (both suites, 4,200 trials, ``trials.parquet`` ``time_s * 10 + 1``).
ROLLOUT_LENGTH_PERCENTILES = (
    24, 134, 171, 188, 204, 215, 224, 236, 246, 252, 259,
    268, 286, 326, 399, 489, 674, 915, 1446, 3221, 4001,
)
METHODS = ("bc", "bojarski", "pfeiffer", "planner", "bc_pretrain_only", "bc_human_only", "bc_masked")
WRITERS = ("lerobot", "batched")


def draw_lengths(num_episodes: int, rng: np.random.Generator) -> np.ndarray:
    """Episode lengths [frames] drawn from :data:`ROLLOUT_LENGTH_PERCENTILES` (inverse CDF)."""
    u = rng.uniform(0.0, 100.0, num_episodes)
    lengths = np.interp(u, np.arange(0, 101, 5), ROLLOUT_LENGTH_PERCENTILES)
    return np.round(lengths).astype(np.int64)


def lengths_from_trials(path: Path, num_episodes: int) -> np.ndarray:
    """``time_s * 10 + 1`` of a ``trials.parquet``, repeated or cut to ``num_episodes``."""
    import pyarrow.parquet as pq

    time_s = pq.read_table(path, columns=["time_s"]).column("time_s").to_numpy()
    lengths = np.round(time_s * 10.0).astype(np.int64) + 1
    return np.resize(lengths, num_episodes)


def rollout_like_episodes(lengths: np.ndarray, seed: int = 0) -> list:
    """Episodes shaped like ``rollout_episode``'s: a random-walk pose and bounded commands."""
    from bcnav_pipeline.constants import ACTION, OBS_STATE
    from bcnav_pipeline.data import Episode, EpisodeMetadata

    rng = np.random.default_rng(seed)
    episodes = []
    for index, num_frames in enumerate(lengths):
        num_frames = int(num_frames)
        poses = np.cumsum(rng.normal(0.0, 0.05, (num_frames, 3)), axis=0) + (5.0, 5.0, 0.0)
        actions = np.column_stack(
            [rng.uniform(0.0, 1.0, num_frames), rng.uniform(-1.5, 1.5, num_frames)]
        ).astype(np.float32)
        actions[-1] = 0.0
        method = METHODS[index % len(METHODS)]
        task_id = f"eval_{(index // 50) % 3}"
        world = ("simple_train", "simple_test")[(index // 150) % 2]
        meta = EpisodeMetadata(
            world=world, task_id=task_id, start=tuple(float(v) for v in poses[0]),
            goal=(1.5, 6.5), seed=index, source="rollout",
            extra={"method": method, "training_seed": 0, "trial": index % 50, "success": bool(index % 3),
                   "collided": False, "timed_out": num_frames == 4001, "decision_steps": num_frames // 40},
        )
        episodes.append(Episode(frames={OBS_STATE: poses.astype(np.float32), ACTION: actions},
                                metadata=meta, task=f"{world}/{task_id}/{method}"))
    return episodes


def time_write(writer: str, episodes: list, workdir: Path, tag: str) -> float:
    """Seconds :func:`write_dataset` takes for ``episodes`` with ``writer`` (wall clock)."""
    from bcnav_pipeline.data import write_dataset
    from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES

    root = workdir / f"{writer}-{tag}"
    kwargs = {} if writer == "batched" else {"writer": writer}
    started = time.perf_counter()
    write_dataset(root, f"bcnav/bench_{writer}", 10, ROLLOUT_FEATURES, episodes, **kwargs)
    elapsed = time.perf_counter() - started
    shutil.rmtree(root)
    return elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bcnav bench data", description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2100, help="Episodes per dataset.")
    parser.add_argument("--repeats", type=int, default=3, help="Timed writes per writer; medians shown.")
    parser.add_argument("--writers", nargs="+", default=list(WRITERS), choices=WRITERS)
    parser.add_argument("--lengths-from", type=Path, default=None, help="A trials.parquet to take lengths from.")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    import lerobot.datasets  # noqa: F401  (import time kept out of the timing)

    rng = np.random.default_rng(args.seed)
    if args.lengths_from is not None:
        lengths = lengths_from_trials(args.lengths_from, args.episodes)
    else:
        lengths = draw_lengths(args.episodes, rng)
    episodes = rollout_like_episodes(lengths, args.seed)
    num_frames = int(lengths.sum())
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(
        f"data writer benchmark: {len(episodes)} episodes, {num_frames:,} frames "
        f"(median {int(np.median(lengths))}), median of {args.repeats} writes; "
        f"{os.cpu_count()} CPUs, load average {load}"
    )
    seconds: dict[str, list[float]] = {writer: [] for writer in args.writers}
    with tempfile.TemporaryDirectory(prefix="bcnav-bench-data-") as tmp:
        for repeat in range(args.repeats):
            for writer in args.writers:
                seconds[writer].append(time_write(writer, episodes, Path(tmp), str(repeat)))
    print(f"{'writer':<10}{'seconds':>10}{'frames/s':>12}{'episodes/s':>12}{'vs first':>10}")
    baseline = statistics.median(seconds[args.writers[0]])
    for writer in args.writers:
        median_s = statistics.median(seconds[writer])
        print(
            f"{writer:<10}{median_s:>10.2f}{num_frames / median_s:>12,.0f}"
            f"{len(episodes) / median_s:>12,.1f}{baseline / median_s:>9.1f}x",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
