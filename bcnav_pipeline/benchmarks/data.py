"""Dataset-writer benchmark: frames/s and episodes/s of :func:`bcnav_pipeline.data.write_dataset`,
and the statistics steps inside it timed on their own.

Usage::

    python -m bcnav_pipeline.benchmarks.data                      # 2,100 rollouts, ~1.27 M frames
    python -m bcnav_pipeline.benchmarks.data --episodes 300 --repeats 3
    python -m bcnav_pipeline.benchmarks.data --features train --episodes 200   # like planner_train
    python -m bcnav_pipeline.benchmarks.data --lengths-from /tmp/paper/stages/evaluate/simple/trials.parquet
    bcnav bench data

``--features rollout`` (default) writes synthetic evaluation rollouts (``ROLLOUT_FEATURES``:
3-float state, 2-float action) with lengths drawn like the paper-scale evaluation's
(``time_s * 10 + 1`` frames of ``trials.parquet``: median 259 frames, 10 % above ~1,450, 1.6 %
at the 4,001-frame time-out) from :data:`ROLLOUT_LENGTH_PERCENTILES`, or taken from a
``trials.parquet`` with ``--lengths-from``; tasks and metadata look like ``rollout_episode``'s
(42 task strings: world/task/method). ``--features train`` writes stacked training samples
(``train_features()``: 72-beam lidar and semantic stacks; 178 statistics dimensions against
the rollouts' 10) with one frame per
20 of those control frames. Each figure is the median of ``--repeats`` passes. Beside the whole
write, on the same episodes: each episode's statistics as the writer computes them
(``fast_episode_stats``) and as LeRobot's ``compute_episode_stats`` does (the same numbers),
and LeRobot's ``aggregate_stats`` fold over the episodes, which the writer runs as is.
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
#: Rows of the table: the whole write, then the statistics steps, each timed on its own.
PARTS = ("write_dataset", "fast_episode_stats", "LeRobot compute_episode_stats", "aggregate_stats fold")
#: Control frames per training sample of ``--features train`` (one decision per 2 m).
FRAMES_PER_DECISION = 20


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


def train_like_episodes(lengths: np.ndarray, seed: int = 0) -> list:
    """Stacked training samples (``train_features()``), one episode per length [samples]."""
    from bcnav_pipeline.data import Episode, EpisodeMetadata, train_features

    rng = np.random.default_rng(seed)
    spec = train_features()
    episodes = []
    for index, num_frames in enumerate(lengths):
        frames = {}
        for key, ft in spec.items():
            shape = (int(num_frames), *ft["shape"])
            if ft["dtype"] == "int64":
                frames[key] = rng.integers(0, 9, shape)
            else:
                frames[key] = rng.uniform(0.0, 10.0, shape).astype(np.float32)
        meta = EpisodeMetadata(world="simple_train", task_id=None, start=(1.0, 2.0, 0.0), goal=(8.0, 9.0),
                               seed=index, source="planner")
        episodes.append(Episode(frames=frames, metadata=meta))
    return episodes


def time_write(episodes: list, features: dict, workdir: Path, tag: str) -> float:
    """Seconds :func:`write_dataset` takes for ``episodes`` (wall clock)."""
    from bcnav_pipeline.data import write_dataset

    root = workdir / f"write-{tag}"
    started = time.perf_counter()
    write_dataset(root, "bcnav/bench", 10, features, episodes)
    elapsed = time.perf_counter() - started
    shutil.rmtree(root)
    return elapsed


def time_statistics(episodes: list, features: dict) -> dict[str, float]:
    """Seconds of each statistics step of :data:`PARTS` over ``episodes``, on the episode
    buffers ``write_dataset`` builds."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.utils.constants import DEFAULT_FEATURES

    from bcnav_pipeline.data import check_episode
    from bcnav_pipeline.data.fast_stats import fast_episode_stats
    from bcnav_pipeline.data.features import normalize_spec
    from bcnav_pipeline.data.frame_files import episode_buffer
    from bcnav_pipeline.data.stats import episode_stats

    spec = normalize_spec(features)
    all_features = {**spec, **DEFAULT_FEATURES}
    buffers, first_frame = [], 0
    for index, episode in enumerate(episodes):
        frames = check_episode(episode, spec, f"episode {index}")
        buffers.append(episode_buffer(all_features, 10, index, first_frame, frames, index % 42))
        first_frame += episode.num_frames
    seconds = {}
    for part, function in (("fast_episode_stats", fast_episode_stats),
                           ("LeRobot compute_episode_stats", episode_stats)):
        started = time.perf_counter()
        per_episode = [function(buffer, all_features) for buffer in buffers]
        seconds[part] = time.perf_counter() - started
    started = time.perf_counter()
    running = per_episode[0]
    for one in per_episode[1:]:
        running = aggregate_stats([running, one])
    seconds["aggregate_stats fold"] = time.perf_counter() - started
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bcnav bench data", description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2100, help="Episodes per dataset.")
    parser.add_argument("--features", choices=("rollout", "train"), default="rollout",
                        help="Rollouts (10 statistics dimensions) or stacked training samples (178).")
    parser.add_argument("--repeats", type=int, default=3, help="Timed passes; medians shown.")
    parser.add_argument(
        "--lengths-from", type=Path, default=None, help="A trials.parquet to take lengths from."
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    import lerobot.datasets  # noqa: F401  (import time kept out of the timing)

    rng = np.random.default_rng(args.seed)
    if args.lengths_from is not None:
        lengths = lengths_from_trials(args.lengths_from, args.episodes)
    else:
        lengths = draw_lengths(args.episodes, rng)
    if args.features == "rollout":
        from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES

        features, episodes = ROLLOUT_FEATURES, rollout_like_episodes(lengths, args.seed)
    else:
        from bcnav_pipeline.data import train_features

        lengths = np.maximum(lengths // FRAMES_PER_DECISION, 1)
        features, episodes = train_features(), train_like_episodes(lengths, args.seed)
    num_frames = int(lengths.sum())
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(
        f"data writer benchmark: {len(episodes)} {args.features} episodes, {num_frames:,} frames "
        f"(median {int(np.median(lengths))}), median of {args.repeats} passes; "
        f"{os.cpu_count()} CPUs, load average {load}"
    )
    seconds: dict[str, list[float]] = {part: [] for part in PARTS}
    with tempfile.TemporaryDirectory(prefix="bcnav-bench-data-") as tmp:
        for repeat in range(args.repeats):
            seconds["write_dataset"].append(time_write(episodes, features, Path(tmp), str(repeat)))
            for part, part_s in time_statistics(episodes, features).items():
                seconds[part].append(part_s)
    print(f"{'part':<32}{'seconds':>10}{'frames/s':>12}{'episodes/s':>12}{'of write':>10}")
    write_s = statistics.median(seconds["write_dataset"])
    for part in PARTS:
        median_s = statistics.median(seconds[part])
        print(
            f"{part:<32}{median_s:>10.2f}{num_frames / median_s:>12,.0f}"
            f"{len(episodes) / median_s:>12,.1f}{median_s / write_s:>9.0%}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
