"""Test-only stages (copied into a temporary project as the module ``fake_stages``).

numbers: writes datasets/fake/numbers.json from generate.seed and generate.episodes_per_suite.
total:   reads it and writes stages/total/sum.json.
FAKE_FAIL=<stage> makes that stage write half its output and raise; FAKE_HANG=<stage> makes it
write half its output and wait to be killed.
"""

import json
import os
import time

from bcnav_pipeline.pipeline import Stage, StageInputError

NUMBERS = "datasets/fake/numbers.json"
TOTAL = "stages/total/sum.json"


def _misbehave(name: str, path) -> None:
    if os.environ.get("FAKE_FAIL") == name:
        path.write_text("half")
        raise RuntimeError(f"{name} failed half-way")
    if os.environ.get("FAKE_BAD_INPUT") == name:
        raise StageInputError(f"{path.name}: corrupt input for {name}")
    if os.environ.get("FAKE_HANG") == name:
        path.write_text("half")
        (path.parent / "HANGING").write_text(str(os.getpid()))
        time.sleep(600)


def run_numbers(ctx) -> None:
    """Write a list of numbers."""
    out = ctx.output_path(NUMBERS)
    _misbehave("numbers", out)
    count = ctx.params.generate.episodes_per_suite
    seed = ctx.params.generate.seed
    ctx.record_seed("generate", seed)
    with ctx.progress("numbers", total=count) as bar:
        values = []
        for k in range(count):
            values.append(seed + k)
            bar.advance()
    out.write_text(json.dumps(values))
    ctx.record("count", count)


def run_total(ctx) -> None:
    """Sum the numbers."""
    values = json.loads(ctx.input_path(NUMBERS).read_text())
    out = ctx.output_path(TOTAL)
    _misbehave("total", out)
    out.write_text(json.dumps({"sum": sum(values)}))


STAGES = [
    Stage(
        name="numbers",
        run=run_numbers,
        params=("generate.seed", "generate.episodes_per_suite"),
        outputs=lambda p: [NUMBERS],
    ),
    Stage(
        name="total",
        run=run_total,
        params=("report.alpha",),
        inputs=lambda p: [NUMBERS],
        outputs=lambda p: [TOTAL],
    ),
]
