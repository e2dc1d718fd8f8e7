"""Training benchmark: samples/s at batch 9 (naive loop vs ours), ms per training step (hand
step vs autograd) and pretrain + finetune time.

Usage::

    bcnav bench train                       # parts steps and phases, paper settings
    bcnav bench train --part steps          # samples/s only (fast)
    bcnav bench train --part hand-step      # ms per step, hand step vs autograd (fast)
    bcnav bench train --part phases --suites urban --workers 1

Part ``steps`` trains each method for ``--step-samples`` samples with (a) a naive PyTorch loop
(``DataLoader(TensorDataset)`` with shuffling, default ``Adam``, ``loss.item()`` and accuracy
per step, oneDNN on), (b) :func:`bcnav_pipeline.training.loop.fit` with autograd and (c) ``fit``
as the pipeline runs it (the model's hand-written step where it has one,
:mod:`bcnav_pipeline.policies.hand_step`); all on the same preprocessed tensors, one torch
thread, medians of ``--repeats`` runs, CPU time.
Part ``hand-step`` times single training steps on the same batches: the hand step and autograd
(``forward`` + ``loss.backward()``) each followed by ``Adam(fused=True).step()`` (the loop's
optimizer), and plain torch (autograd with the default ``torch.optim.Adam``); plus one dropout
mask of the bc step's shape drawn as the hand step draws it and as ``nn.functional.dropout``
does.
Part ``phases`` runs the real pretrain and finetune jobs
(:func:`bcnav_pipeline.training.run_one.run_job` on a process pool, checkpoints and logs
included, longest first as in the stage) on synthetic
datasets with the row counts of the paper-scale run (:data:`SUITE_SIZES`), for every method,
one seed, per suite, and prints the wall time of each phase and when each job finished.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader, TensorDataset

from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.config import Params
from bcnav_pipeline.parallel import run_jobs
from bcnav_pipeline.policies import compute_stats, default_config, get_method, make_policy
from bcnav_pipeline.policies.bc import hand_step_bc
from bcnav_pipeline.training.data import FrameTable, table_from_frames
from bcnav_pipeline.training.job_cost import estimated_seconds
from bcnav_pipeline.training.loop import LoopSettings, epoch_batches, fit
from bcnav_pipeline.training.plan import TrainJob, phase_settings
from bcnav_pipeline.training.run_one import prepare_table, run_job_on_table

METHODS = ("bc", "bojarski", "pfeiffer")

SUITE_SIZES = {
    "simple": {"planner_train": 2250, "planner_raw": 21186, "human_train": 171, "human_raw": 2604},
    "urban": {"planner_train": 7467, "planner_raw": 59247, "human_train": 228, "human_raw": 2965},
}
"""Rows of each training dataset in the paper-scale run (``meta/info.json`` ``total_frames``):
decision rows (stacked, augmented) of ``*_train``, control frames of ``*_raw``."""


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
    started = time.thread_time()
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
    return len(targets) / (time.thread_time() - started)


def fit_samples_per_s(method: str, samples: int, batch_size: int, hand_step: bool = True) -> float:
    """Samples per CPU second of one epoch of :func:`fit` (with or without the hand step)."""
    policy, inputs, targets = _prepared(method, samples)
    settings = LoopSettings(epochs=1, batch_size=batch_size, seed=0)
    started = time.thread_time()
    fit(policy, (inputs, targets), settings, metrics=policy.processor.metrics, use_hand_step=hand_step)
    return len(targets) / (time.thread_time() - started)


def bench_steps(samples: int, batch_size: int, repeats: int) -> None:
    torch.set_num_threads(1)
    print(f"samples/s at batch {batch_size}, 1 thread, {samples} samples per method, CPU time, ")
    print(f"median of {repeats} (the three loops alternate, so load changes hit them alike)")
    print(f"{'method':10s} {'naive':>9s} {'autograd':>9s} {'ours':>9s} {'ours/naive':>11s} "
          f"{'ours/autograd':>14s}")
    for method in METHODS:
        fit_samples_per_s(method, min(samples, 450), batch_size)  # warm-up (numba cache, allocator)
        runs: dict[str, list[float]] = {"naive": [], "autograd": [], "ours": []}
        for _ in range(repeats):
            runs["naive"].append(naive_samples_per_s(method, samples, batch_size))
            runs["autograd"].append(fit_samples_per_s(method, samples, batch_size, hand_step=False))
            runs["ours"].append(fit_samples_per_s(method, samples, batch_size))
        naive, autograd, ours = (statistics.median(runs[k]) for k in ("naive", "autograd", "ours"))
        print(
            f"{method:10s} {naive:9.0f} {autograd:9.0f} {ours:9.0f} {ours / naive:11.2f} "
            f"{ours / autograd:14.2f}"
        )


def _step_ms(method: str, batches: list, kind: str) -> float:
    """CPU ms per training step over ``batches``: ``kind`` is ``hand`` or ``autograd`` (each
    with ``Adam(fused=True)``, as :func:`fit` makes it) or ``plain`` (autograd, default Adam)."""
    policy, _, _ = _prepared(method, 90)
    params = list(policy.parameters())
    optimizer = torch.optim.Adam(params, lr=1e-3) if kind == "plain" else \
        torch.optim.Adam(params, lr=1e-3, fused=True)
    policy.train()
    hand_step = policy.hand_step() if kind == "hand" else None
    started = time.thread_time()
    for xb, yb in batches:
        if hand_step is not None:
            hand_step(*xb, yb)
        else:
            loss = policy.loss(policy(*xb), yb)
            optimizer.zero_grad()
            loss.backward()
        optimizer.step()
    return (time.thread_time() - started) / len(batches) * 1e3


def _mask_ms(shape: tuple[int, ...], p: float, draw: str, repeats: int = 200) -> float:
    """CPU ms per dropout mask of ``shape``: the bc hand step's draw or torch's own."""
    ones = torch.ones(shape)
    started = time.thread_time()
    for _ in range(repeats):
        if draw == "hand":
            hand_step_bc.dropout_multiplier(shape, p)
        else:
            torch.nn.functional.dropout(ones, p, training=True)
    return (time.thread_time() - started) / repeats * 1e3


def bench_hand_step(samples: int, batch_size: int, repeats: int) -> None:
    """ms per step at ``batch_size``: hand step vs autograd vs plain torch, per method."""
    torch.set_num_threads(1)
    load = os.getloadavg()[0]
    print(f"ms per training step at batch {batch_size}, 1 thread, CPU time, median of {repeats} runs "
          f"of {samples // batch_size} steps (the loops alternate); load average {load:.2f} on "
          f"{os.cpu_count()} CPUs")
    print(f"{'method':10s} {'hand':>7s} {'autograd':>9s} {'plain':>7s} {'autograd/hand':>14s} "
          f"{'plain/hand':>11s}")
    onednn = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = False  # as fit runs
    try:
        for method in METHODS:
            policy, inputs, targets = _prepared(method, samples)
            batches, _ = epoch_batches(inputs, targets, batch_size, torch.Generator().manual_seed(0))
            batches = [batch for batch in batches if len(batch[1]) == batch_size]
            kinds = ("hand", "autograd", "plain") if policy.hand_step() is not None else ("autograd", "plain")
            _step_ms(method, batches[:20], kinds[0])  # warm-up (numba cache, allocator)
            runs: dict[str, list[float]] = {kind: [] for kind in kinds}
            for _ in range(repeats):
                for kind in kinds:
                    torch.manual_seed(0)
                    runs[kind].append(_step_ms(method, batches, kind))
            ms = {kind: statistics.median(values) for kind, values in runs.items()}
            if "hand" in ms:
                print(f"{method:10s} {ms['hand']:7.3f} {ms['autograd']:9.3f} {ms['plain']:7.3f} "
                      f"{ms['autograd'] / ms['hand']:14.2f} {ms['plain'] / ms['hand']:11.2f}")
            else:
                print(f"{method:10s} {'-':>7s} {ms['autograd']:9.3f} {ms['plain']:7.3f} "
                      f"{'-':>14s} {'-':>11s}")
    finally:
        torch.backends.mkldnn.enabled = onednn
    config = default_config("bc")
    shape = (batch_size, 2 * config.conv_units, config.num_segments // config.pool_size)
    hand = statistics.median(_mask_ms(shape, config.dropout, "hand") for _ in range(repeats))
    torch_own = statistics.median(_mask_ms(shape, config.dropout, "torch") for _ in range(repeats))
    print(f"bc dropout mask {shape}, p={config.dropout}: hand step's draw {hand:.3f} ms, "
          f"nn.functional.dropout {torch_own:.3f} ms; load average now {os.getloadavg()[0]:.2f}")


def _suite_tables(sizes: dict[str, int], seed: int) -> dict[str, FrameTable]:
    return {
        "planner_train": _table("bc", sizes["planner_train"], 15, seed),
        "planner_raw": _table("pfeiffer", sizes["planner_raw"], 150, seed + 1),
        "human_train": _table("bc", sizes["human_train"], 19, seed + 2),
        "human_raw": _table("pfeiffer", sizes["human_raw"], 250, seed + 3),
    }


def _phase_jobs(params: Params, phase: str, suites: list[str], root: Path) -> list[TrainJob]:
    """One job per (suite, method) of ``phase``, seed 0, as the pipeline plans them."""
    phase_params = getattr(params.train, phase)
    jobs: list[TrainJob] = []
    for suite in suites:
        for method in (*METHODS, "bc_human_only") if phase == "finetune" else METHODS:
            rate = "train" if get_method(method).data_rate == "decision" else "raw"
            source = "planner" if phase == "pretrain" else "human"
            init = None
            if phase == "finetune" and get_method(method).pretrained:
                init = root / "runs" / "pretrain" / suite / method
            jobs.append(
                TrainJob(
                    method=method,
                    suite=suite,
                    seed=0,
                    data_root=root / suite / f"{source}_{rate}",
                    out_dir=root / "runs" / phase / suite / method,
                    settings=phase_settings(phase_params, method, 0),
                    init_checkpoint=init,
                    checkpoint_every=params.train.checkpoint_every_epochs,
                    mirror=phase_params.mirror,
                )
            )
    return jobs


def bench_phases(params: Params, suite_sizes: dict[str, dict[str, int]], workers: int) -> None:
    """Run pretrain then finetune jobs for every method, one seed, for each suite given."""
    print(
        f"pretrain ({params.train.pretrain.epochs} epochs) + finetune "
        f"({params.train.finetune.epochs} epochs), batch {params.train.pretrain.batch_size}, "
        f"control frames/epoch capped at {params.train.pretrain.max_control_frames_per_epoch}, "
        f"{workers} worker process(es); rows per suite: {suite_sizes}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        tables: dict[Path, FrameTable] = {}
        for index, (suite, sizes) in enumerate(suite_sizes.items()):
            for name, table in _suite_tables(sizes, seed=10 * index).items():
                tables[root / suite / name] = table
        total_started = time.perf_counter()
        for phase in ("pretrain", "finetune"):
            jobs = _phase_jobs(params, phase, list(suite_sizes), root)
            started = time.perf_counter()
            times: dict[str, float] = {}

            def done(job: TrainJob, summary: dict, times=times, started=started) -> None:
                times[f"{job.suite}/{job.method}"] = time.perf_counter() - started

            cpu_started = _cpu_seconds()
            _run_in_memory(jobs, workers, done, tables)
            print(
                f"  {phase}: {time.perf_counter() - started:6.1f} s wall, "
                f"{_cpu_seconds() - cpu_started:6.1f} s CPU (this process + its finished workers)"
            )
            for key, value in sorted(times.items(), key=lambda item: item[1]):
                print(f"    {key:24s} done at {value:6.1f} s")
        total = time.perf_counter() - total_started
        print(f"pretrain + finetune, {len(suite_sizes)} suite(s): {total:.1f} s wall")


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its exited children (pool workers):
    a figure the other load on a shared machine disturbs less than wall time."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _run_in_memory(jobs, workers, done, tables) -> None:
    """The jobs with the synthetic tables handed to the workers (no dataset files here)."""
    pairs = [(job, tables.get(Path(job.data_root))) for job in jobs]
    run_jobs(run_job_on_table, pairs, workers=workers,
             costs=[estimated_seconds(job, table) for job, table in pairs],
             on_done=lambda index, summary: done(jobs[index], summary))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("steps", "hand-step", "phases", "all"), default="all")
    parser.add_argument("--step-samples", type=int, default=1800)
    parser.add_argument("--repeats", type=int, default=3, help="runs per loop in part steps")
    parser.add_argument("--batch-size", type=int, default=9)
    parser.add_argument("--suites", default=",".join(SUITE_SIZES), help="comma-separated suite names")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--pretrain-epochs", type=int, default=None)
    parser.add_argument("--finetune-epochs", type=int, default=None)
    args = parser.parse_args(argv)
    if args.part in ("steps", "all"):
        bench_steps(args.step_samples, args.batch_size, args.repeats)
    if args.part == "hand-step":
        bench_hand_step(args.step_samples, args.batch_size, args.repeats)
    if args.part in ("phases", "all"):
        params = Params()
        if args.pretrain_epochs:
            params.train.pretrain.epochs = args.pretrain_epochs
        if args.finetune_epochs:
            params.train.finetune.epochs = args.finetune_epochs
        suites = [name.strip() for name in args.suites.split(",") if name.strip()]
        bench_phases(params, {name: SUITE_SIZES[name] for name in suites}, args.workers)


if __name__ == "__main__":
    main()
