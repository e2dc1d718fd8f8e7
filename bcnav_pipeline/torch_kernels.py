"""Torch settings for this project's small models.

oneDNN (``torch.backends.mkldnn``) pays a per-call set-up that costs more than the arithmetic of
these nets at the batch sizes they run at (training batches of 9, evaluation batches of one
job's trials), so training and evaluation both run with it off.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def onednn_off() -> Iterator[None]:
    """oneDNN off inside the block, restored after (``torch.backends.mkldnn.flags`` would also
    warn about TF32)."""
    import torch

    previous = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = previous
