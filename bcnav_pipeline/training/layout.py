"""Where training runs live in a project (paths relative to the project root).

``stages/<phase>/<suite>/<method>/seed-<k>/`` holds one checkpoint (see :mod:`.checkpoint`) and
its ``log.csv``; evaluation loads ``run_dir("finetune", suite, method, seed)``.
"""

from __future__ import annotations

from bcnav_pipeline.policies import get_method

PRETRAIN = "pretrain"
FINETUNE = "finetune"


def run_dir(phase: str, suite: str, method: str, seed: int) -> str:
    return f"stages/{phase}/{suite}/{method}/seed-{seed}"


def phase_dir(phase: str, suite: str) -> str:
    """The folder holding every run of ``phase`` in ``suite`` (one declared output per suite, so
    the stage's outputs do not change with the methods or seeds it enumerates)."""
    return f"stages/{phase}/{suite}"


def training_dataset(suite: str, source: str, method: str) -> str:
    """``datasets/<suite>/<source>_train`` (decision-rate methods) or ``<source>_raw``."""
    kind = "train" if get_method(method).data_rate == "decision" else "raw"
    return f"datasets/{suite}/{source}_{kind}"


def pretrain_methods(methods: list[str]) -> list[str]:
    """Methods that stage ``pretrain`` trains: the pretrained ones and those they start from."""
    out: list[str] = []
    for method in methods:
        spec = get_method(method)
        if spec.pretrained and spec.init_from and spec.init_from not in out:
            out.append(spec.init_from)
    return out
