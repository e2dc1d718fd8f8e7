"""Share datasets: push to a Hugging Face hub with LeRobot's ``push_to_hub``, or export a
hub-format copy (data, meta, README.md card) for a manual upload.

The push uses the real ``huggingface_hub`` client, so ``HF_ENDPOINT`` points it at another
hub (tests use a loopback fake hub). It never writes into the local dataset folder.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from .card import build_card, card_arguments
from .catalog import describe
from .layout import CARD_FILE, DATA_DIR
from .reader import load_lerobot
from .validate import validate_dataset

logger = logging.getLogger(__name__)

REPO_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*/[A-Za-z0-9][A-Za-z0-9_.-]*$")


class HubUnavailableError(RuntimeError):
    """No push possible: offline, no token, token rejected or the hub unreachable."""


@dataclass(frozen=True)
class PushResult:
    repo_id: str
    endpoint: str
    branch: str | None
    url: str


def check_repo_id(repo_id: str) -> str:
    """``repo_id`` if it reads ``user/name``; ``ValueError`` otherwise."""
    if not REPO_ID_RE.match(repo_id or "") or ".." in repo_id:
        raise ValueError(f"repo id {repo_id!r} must look like user/name")
    return repo_id


def hub_readiness() -> tuple[str, str]:
    """``(endpoint, token)`` for a push, or :class:`HubUnavailableError` saying what is missing."""
    from huggingface_hub import constants, get_token

    if constants.HF_HUB_OFFLINE:
        raise HubUnavailableError(
            "offline: HF_HUB_OFFLINE is set, so nothing can be pushed; unset it (or set "
            "HF_HUB_OFFLINE=0) and try again. Nothing was changed."
        )
    token = get_token()
    if not token:
        raise HubUnavailableError(
            "no Hugging Face token: set HF_TOKEN or run `hf auth login`, then try again. Nothing was changed."
        )
    return constants.ENDPOINT, token


def push_dataset(
    root: Path,
    repo_id: str,
    private: bool = False,
    branch: str | None = None,
    project_root: Path | None = None,
    license: str = "apache-2.0",
) -> PushResult:
    """Validate the dataset at ``root`` and push it (data, meta, card, ``v3.0`` tag) to ``repo_id``.

    Raises ``ValueError`` for a bad repo id or an invalid dataset and
    :class:`HubUnavailableError` when offline, without a token, or when the hub refuses or
    cannot be reached. Before the push nothing is sent; the local folder is never modified.
    """
    from huggingface_hub import HfApi
    from huggingface_hub.errors import HfHubHTTPError

    check_repo_id(repo_id)
    endpoint, token = hub_readiness()
    problems = validate_dataset(root, load_check=False)
    if problems:
        raise ValueError(f"{root}: not pushed, the dataset is invalid: " + "; ".join(problems))
    summary = describe(root, project_root)
    card_kwargs = card_arguments(summary, repo_id, license)
    card_kwargs.pop("repo_id")
    tags, card_license = card_kwargs.pop("tags"), card_kwargs.pop("license")
    dataset = load_lerobot(root, repo_id=repo_id)
    try:
        if branch:
            # Branch off main first: LeRobot branches off the "v3.0" tag, absent on a new repo.
            api = HfApi(endpoint=endpoint, token=token)
            api.create_repo(repo_id, repo_type="dataset", private=private, exist_ok=True)
            api.create_branch(repo_id, branch=branch, repo_type="dataset", exist_ok=True)
        dataset.push_to_hub(
            branch=branch, tags=tags, license=card_license, private=private, push_videos=False, **card_kwargs
        )
    except HfHubHTTPError as exc:
        status = getattr(exc.response, "status_code", None)
        if status in (401, 403):
            raise HubUnavailableError(f"the hub at {endpoint} refused the token ({status}): {exc}") from None
        raise
    except OSError as exc:  # connection refused, DNS, TLS ...
        raise HubUnavailableError(f"cannot reach the hub at {endpoint}: {exc}") from None
    except Exception as exc:
        if type(exc).__module__.startswith("httpx"):
            raise HubUnavailableError(f"cannot reach the hub at {endpoint}: {exc}") from None
        raise
    url = f"{endpoint}/datasets/{repo_id}" + (f"/tree/{branch}" if branch else "")
    logger.info("pushed %s to %s", root, url)
    return PushResult(repo_id=repo_id, endpoint=endpoint, branch=branch, url=url)


def export_dataset(
    root: Path,
    out_dir: Path,
    repo_id: str,
    project_root: Path | None = None,
    license: str = "apache-2.0",
) -> Path:
    """Write a hub-format copy of ``root`` (``data/``, ``meta/``, ``README.md``) to ``out_dir``.

    ``out_dir`` must not exist or be empty. The copy is checked to load with
    ``LeRobotDataset(repo_id, root=out_dir)`` before it is moved into place.
    """
    root, out_dir = Path(root), Path(out_dir)
    check_repo_id(repo_id)
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise ValueError(f"{out_dir}: exists and is not empty")
    if out_dir.resolve() == root.resolve() or root.resolve() in out_dir.resolve().parents:
        raise ValueError(f"{out_dir}: must be outside the dataset folder {root}")
    problems = validate_dataset(root, load_check=False)
    if problems:
        raise ValueError(f"{root}: not exported, the dataset is invalid: " + "; ".join(problems))
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f".{out_dir.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        shutil.copytree(root / DATA_DIR, tmp / DATA_DIR)
        shutil.copytree(root / "meta", tmp / "meta")
        build_card(root, repo_id, project_root, license).save(tmp / CARD_FILE)
        loaded = load_lerobot(tmp, repo_id=repo_id)
        if len(loaded) != int(describe(root, project_root)["frames"]):
            raise RuntimeError(f"export check failed: {len(loaded)} frames loaded")
        if out_dir.exists():
            out_dir.rmdir()
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    logger.info("exported %s to %s", root, out_dir)
    return out_dir
