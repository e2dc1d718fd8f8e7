"""Training benchmark: samples/s at batch 9 (naive loop vs ours) and pretrain + finetune time.

Usage::

    python -m bcnav_pipeline.benchmarks.train                  # both parts, paper settings
    python -m bcnav_pipeline.benchmarks.train --part steps     # samples/s only (fast)
    python -m bcnav_pipeline.benchmarks.train --part phases --suites 1 --workers 1

Part ``steps`` trains each method for ``--step-samples`` samples with (a) a naive PyTorch loop
(``DataLoader(TensorDataset)`` with shuffling, default ``Adam``, ``loss.item()`` and accuracy
per step, oneDNN on) and (b) :func:`bcnav_pipeline.training.loop.fit`; both on the same
preprocessed tensors, one torch thread. Part ``phases`` runs the real pretrain and finetune jobs
(:func:`bcnav_pipeline.training.jobs.run_jobs`, checkpoints and logs included) on synthetic
datasets of the sizes the paper implies, for every method, one seed, per suite.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader, TensorDataset

from bcnav_pipeline.config import Params
from bcnav_pipeline.policies import compute_stats, default_config, get_method, make_policy
from bcnav_pipeline.training.data import FrameTable, table_from_frames
from bcnav_pipeline.training.jobs import TrainJob, phase_settings, run_jobs
from bcnav_pipeline.training.loop import LoopSettings, fit
from bcnav_pipeline.training.runner import prepare_table
from bcnav_pipeline.training.synthetic import control_episodes, decision_episodes

METHODS = ("bc", "bojarski", "pfeiffer")


def _table(method: str, samples: int, per_episode: int, seed: int) -> FrameTable:
    episodes = max(1, samples // per_episode)
    if get_method(method).data_rate == "decision":
        return table_from_frames(decision_episodes(episodes, per_episode, seed=seed))
    return table_from_frames(control_episodes(episodes, per_episode, seed=seed))


def _prepared(method: str, samples: int):
    table = _table(method, samples, 15 if method.startswith("bc") else 150, seed=0)
    config = default_config(method)
    table = prepare_table(method, config, table)
    torch.manual_seed(0)
    policy = make_policy(method, config, compute_stats(method, config, table.columns))
    return policy, policy.processor.inputs(table.columns), policy.processor.targets(table.columns)


def naive_samples_per_s(method: str, samples: int, batch_size: int) -> float:
    """A typical first PyTorch loop over the same tensors."""
    policy, inputs, targets = _prepared(method, samples)
    loader = DataLoader(TensorDataset(*inputs, targets), batch_size=batch_size, shuffle=True)
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    policy.train()
    started = time.perf_counter()
    total, correct = 0.0, 0.0
    for *xb, yb in loader:
        optimizer.zero_grad()
        output = policy(*xb)
        loss = policy.loss(output, yb)
        loss.backward()
        optimizer.step()
        total += loss.item() * len(yb)
        if yb.dtype == torch.int64:
            correct += (output.argmax(1) == yb).sum().item()
    return len(targets) / (time.perf_counter() - started)


def fit_samples_per_s(method: str, samples: int, batch_size: int) -> float:
    policy, inputs, targets = _prepared(method, samples)
    settings = LoopSettings(epochs=1, batch_size=batch_size, seed=0)
    started = time.perf_counter()
    fit(policy, (inputs, targets), settings, metrics=policy.processor.metrics)
    return len(targets) / (time.perf_counter() - started)


def bench_steps(samples: int, batch_size: int) -> None:
    torch.set_num_threads(1)
    print(f"samples/s at batch {batch_size}, 1 thread, {samples} samples per method")
    print(f"{'method':10s} {'naive':>9s} {'ours':>9s} {'ratio':>6s}")
    for method in METHODS:
        naive_samples_per_s(method, min(samples, 450), batch_size)  # warm-up
        naive = naive_samples_per_s(method, samples, batch_size)
        ours = fit_samples_per_s(method, samples, batch_size)
        print(f"{method:10s} {naive:9.0f} {ours:9.0f} {ours / naive:6.2f}")


def _write_suite_tables(params: Params, sizes: dict[str, int], seed: int) -> dict[str, FrameTable]:
    return {
        "planner_train": _table("bc", sizes["planner_train"], 15, seed),
        "planner_raw": _table("pfeiffer", sizes["planner_raw"], 150, seed + 1),
        "human_train": _table("bc", sizes["human_train"], 24, seed + 2),
        "human_raw": _table("pfeiffer", sizes["human_raw"], 250, seed + 3),
    }


def bench_phases(params: Params, suites: int, sizes: dict[str, int], workers: int) -> None:
    """Run pretrain then finetune jobs for every method, one seed, ``suites`` suites."""
    print(
        f"pretrain ({params.train.pretrain.epochs} epochs) + finetune "
        f"({params.train.finetune.epochs} epochs), batch {params.train.pretrain.batch_size}, "
        f"control frames/epoch capped at {params.train.pretrain.max_control_frames_per_epoch}, "
        f"{workers} worker process(es); data per suite: {sizes}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        tables: dict[Path, FrameTable] = {}
        for s in range(suites):
            for name, table in _write_suite_tables(params, sizes, seed=10 * s).items():
                tables[root / f"suite{s}" / name] = table
        if True:
            total_started = time.perf_counter()
            for phase in ("pretrain", "finetune"):
                phase_params = getattr(params.train, phase)
                jobs: list[TrainJob] = []
                for s in range(suites):
                    for method in (*METHODS, "bc_human_only") if phase == "finetune" else METHODS:
                        rate = "train" if get_method(method).data_rate == "decision" else "raw"
                        source = "planner" if phase == "pretrain" else "human"
                        init = None
                        if phase == "finetune" and get_method(method).pretrained:
                            init = root / "runs" / "pretrain" / f"suite{s}" / method
                        jobs.append(
                            TrainJob(
                                method=method,
                                suite=f"suite{s}",
                                seed=0,
                                data_root=root / f"suite{s}" / f"{source}_{rate}",
                                out_dir=root / "runs" / phase / f"suite{s}" / method,
                                settings=phase_settings(phase_params, method, 0),
                                init_checkpoint=init,
                                checkpoint_every=params.train.checkpoint_every_epochs,
                            )
                        )
                started = time.perf_counter()
                times: dict[str, float] = {}

                def done(job: TrainJob, summary: dict, times=times, started=started) -> None:
                    times[f"{job.suite}/{job.method}"] = time.perf_counter() - started

                _run_in_memory(jobs, workers, done, tables)
                print(f"  {phase}: {time.perf_counter() - started:6.1f} s wall")
                for key, value in sorted(times.items()):
                    print(f"    {key:24s} done at {value:6.1f} s")
            total = time.perf_counter() - total_started
            print(f"pretrain + finetune, {suites} suite(s): {total:.1f} s ({total / suites:.1f} s/suite)")


def _run_in_memory(jobs, workers, done, tables) -> None:
    """``run_jobs`` with the synthetic tables handed to the workers (no dataset files here)."""
    run_jobs(jobs, workers=workers, on_done=done, tables=tables)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("steps", "phases", "all"), default="all")
    parser.add_argument("--step-samples", type=int, default=1800)
    parser.add_argument("--batch-size", type=int, default=9)
    parser.add_argument("--suites", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--planner-train", type=int, default=3000, help="decision samples (x3 aug.)")
    parser.add_argument("--planner-raw", type=int, default=30000, help="control frames")
    parser.add_argument("--human-train", type=int, default=300, help="decision samples (x3 aug.)")
    parser.add_argument("--human-raw", type=int, default=3000, help="control frames")
    parser.add_argument("--pretrain-epochs", type=int, default=None)
    parser.add_argument("--finetune-epochs", type=int, default=None)
    args = parser.parse_args(argv)
    if args.part in ("steps", "all"):
        bench_steps(args.step_samples, args.batch_size)
    if args.part in ("phases", "all"):
        params = Params()
        if args.pretrain_epochs:
            params.train.pretrain.epochs = args.pretrain_epochs
        if args.finetune_epochs:
            params.train.finetune.epochs = args.finetune_epochs
        sizes = {
            "planner_train": args.planner_train,
            "planner_raw": args.planner_raw,
            "human_train": args.human_train,
            "human_raw": args.human_raw,
        }
        bench_phases(params, args.suites, sizes, args.workers)


if __name__ == "__main__":
    main()
