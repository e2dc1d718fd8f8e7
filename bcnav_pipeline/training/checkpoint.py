"""Checkpoints: ``model.safetensors`` + ``config.json`` + ``stats.json`` (+ ``training_state.pt``).

A checkpoint folder holds everything needed to rebuild a policy without the training data:

* ``model.safetensors``: the model's state dict;
* ``config.json``: ``{"format", "version", "method", "config", "parameter_count", "epochs_done"}``;
* ``stats.json``: the dataset stats the processor normalises with;
* ``training_state.pt`` (optional): optimizer state and epochs done, for resuming.

:func:`load_checkpoint` checks the method (when the caller names the one it expects) and every
tensor's shape before loading, and says which key and shape differ.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from bcnav_pipeline.policies import PolicyConfigError, UnknownMethodError, get_method
from bcnav_pipeline.policies.policy import Policy, make_policy

FORMAT = "bcnav-policy"
VERSION = 1
MODEL_FILE = "model.safetensors"
CONFIG_FILE = "config.json"
STATS_FILE = "stats.json"
TRAINING_STATE_FILE = "training_state.pt"


class CheckpointError(ValueError):
    """A checkpoint that is missing, malformed, of another method, or of another shape."""


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _atomic_write_json(path: Path, data: Any) -> None:
    _atomic_write_bytes(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def save_checkpoint(
    directory: Path,
    policy: Policy,
    *,
    epochs_done: int | None = None,
    optimizer: torch.optim.Optimizer | None = None,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write ``policy`` (and, given ``optimizer``, the training state) into ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in policy.model.state_dict().items()}
    tmp = directory / (MODEL_FILE + ".tmp")
    # One metadata entry: safetensors writes its metadata map in a random order per call (a Rust
    # HashMap), and the same weights must give the same bytes. The method is in config.json.
    save_file(state, str(tmp), metadata={"format": FORMAT})
    os.replace(tmp, directory / MODEL_FILE)
    _atomic_write_json(directory / STATS_FILE, policy.stats)
    _atomic_write_json(
        directory / CONFIG_FILE,
        {
            "format": FORMAT,
            "version": VERSION,
            "method": policy.method,
            "config": policy.config.to_dict(),
            "parameter_count": sum(v.numel() for v in policy.model.parameters()),
            "epochs_done": epochs_done,
            **({"extra": extra} if extra else {}),
        },
    )
    if optimizer is not None:
        tmp = directory / (TRAINING_STATE_FILE + ".tmp")
        torch.save({"epochs_done": epochs_done, "optimizer": optimizer.state_dict()}, tmp)
        os.replace(tmp, directory / TRAINING_STATE_FILE)
    return directory


def read_checkpoint_config(directory: Path) -> dict[str, Any]:
    """The parsed ``config.json`` of a checkpoint, checked for format and version."""
    path = Path(directory) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(f"{directory}: not a checkpoint (no {CONFIG_FILE})")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a {FORMAT} checkpoint config")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{path}: version {data.get('version')!r}, expected {VERSION}")
    return data


def _check_shapes(directory: Path, state: dict[str, torch.Tensor], policy: Policy, what: str) -> None:
    expected = policy.model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        raise CheckpointError(
            f"{directory}: weights do not fit {what}: missing {missing}, unexpected {unexpected}"
        )
    for key, value in expected.items():
        if tuple(state[key].shape) != tuple(value.shape):
            raise CheckpointError(
                f"{directory}: weight {key!r} has shape {tuple(state[key].shape)}, "
                f"{what} expects {tuple(value.shape)}"
            )


def _read_weights(directory: Path) -> dict[str, torch.Tensor]:
    path = Path(directory) / MODEL_FILE
    if not path.is_file():
        raise CheckpointError(f"{directory}: not a checkpoint (no {MODEL_FILE})")
    try:
        return load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise CheckpointError(f"{path}: unreadable safetensors file: {exc}") from None


def load_checkpoint(directory: Path, expected_method: str | None = None) -> Policy:
    """Rebuild the policy saved in ``directory`` (in eval mode).

    Raises :class:`CheckpointError` if files are missing, the method differs from
    ``expected_method``, or a weight's shape does not match the saved config.
    """
    directory = Path(directory)
    meta = read_checkpoint_config(directory)
    method = meta.get("method")
    if expected_method is not None and method != expected_method:
        raise CheckpointError(
            f"{directory}: checkpoint is of method {method!r}, expected {expected_method!r}"
        )
    try:
        spec = get_method(str(method))
        config = spec.config_cls().from_dict(meta.get("config") or {})
    except (UnknownMethodError, PolicyConfigError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{directory / CONFIG_FILE}: {exc}") from None
    stats_path = directory / STATS_FILE
    if not stats_path.is_file():
        raise CheckpointError(f"{directory}: not a checkpoint (no {STATS_FILE})")
    stats = json.loads(stats_path.read_text())
    policy = make_policy(spec.name, config, stats)
    state = _read_weights(directory)
    _check_shapes(directory, state, policy, f"a {spec.name} model with the saved config")
    policy.model.load_state_dict(state)
    policy.eval()
    return policy


def load_weights_into(policy: Policy, directory: Path) -> None:
    """Initialise ``policy``'s model from a checkpoint of a compatible method (fine-tuning).

    The checkpoint's method must be ``policy``'s own or the one its spec initialises from, and
    every weight must have the shape ``policy`` expects.
    """
    directory = Path(directory)
    meta = read_checkpoint_config(directory)
    allowed = {policy.method, get_method(policy.method).init_from} - {None}
    if meta.get("method") not in allowed:
        raise CheckpointError(
            f"{directory}: checkpoint is of method {meta.get('method')!r}, cannot initialise "
            f"{policy.method!r} (needs one of {sorted(allowed)})"
        )
    state = _read_weights(directory)
    _check_shapes(directory, state, policy, f"the {policy.method} model being trained")
    policy.model.load_state_dict(state)


def load_training_state(directory: Path) -> dict[str, Any] | None:
    """``{"epochs_done", "optimizer"}`` of a resumable checkpoint, or ``None`` if absent."""
    path = Path(directory) / TRAINING_STATE_FILE
    if not path.is_file():
        return None
    return torch.load(path, weights_only=True)
