"""A loopback fake of the Hugging Face Hub HTTP API, enough for the real ``huggingface_hub``
client to create a dataset repo, branch, commit files, tag, list refs and download snapshots.

Started by a test on 127.0.0.1 (a free port), pointed at with ``HF_ENDPOINT``; it keeps every
repository in memory (commits are full snapshots) and records each request it served. Write
requests need ``Authorization: Bearer <token>`` with one of ``tokens``.

Usage::

    with FakeHub(tokens={"hf_test"}) as hub:
        env = {"HF_ENDPOINT": hub.url, "HF_TOKEN": "hf_test", "HF_HUB_OFFLINE": "0"}
        ...
        hub.files("user/name")   # {path: bytes} on main
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
import threading
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

import yaml

API_RE = re.compile(
    r"^/api/(?P<type>datasets|models|spaces)/(?P<repo>[^/]+/[^/]+)"
    r"(?:/(?P<action>preupload|commit|tag|branch|revision|refs|tree|paths-info)(?:/(?P<rest>.*))?)?$"
)
RESOLVE_RE = re.compile(
    r"^/(?:(?P<type>datasets|spaces)/)?(?P<repo>[^/]+/[^/]+)/resolve/(?P<rev>[^/]+)/(?P<path>.+)$"
)


@dataclass
class Repo:
    repo_type: str
    private: bool
    commits: dict[str, dict[str, bytes]] = field(default_factory=dict)
    branches: dict[str, str] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)
    log: list[str] = field(default_factory=list)

    def resolve(self, revision: str) -> str | None:
        revision = unquote(revision)
        if revision in self.branches:
            return self.branches[revision]
        if revision in self.tags:
            return self.tags[revision]
        return revision if revision in self.commits else None


class FakeHub:
    """In-memory hub served on ``self.url`` from a background thread (context manager)."""

    def __init__(self, tokens: set[str] | None = None) -> None:
        self.tokens = set(tokens or {"hf_fake_token"})
        self.repos: dict[str, Repo] = {}
        self.requests: list[tuple[str, str]] = []
        self.validated_cards: list[dict[str, Any]] = []
        self.lock = threading.Lock()
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        assert self._server is not None
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}"

    def __enter__(self) -> FakeHub:
        hub = self

        class Handler(_Handler):
            fake = hub

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.05})
        self._thread.daemon = True
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        assert self._server is not None and self._thread is not None
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def files(self, repo_id: str, revision: str = "main") -> dict[str, bytes]:
        """Files of ``repo_id`` at ``revision`` (branch, tag or commit)."""
        repo = self.repos[repo_id]
        commit = repo.resolve(revision)
        if commit is None:
            raise KeyError(f"{repo_id}: no revision {revision}")
        return dict(repo.commits[commit])


def _commit_id(parent: str | None, files: dict[str, bytes], message: str) -> str:
    digest = hashlib.sha1((parent or "").encode() + message.encode())
    for path in sorted(files):
        digest.update(path.encode() + b"\0" + hashlib.sha1(files[path]).digest())
    return digest.hexdigest()


class _Handler(BaseHTTPRequestHandler):
    fake: FakeHub
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:
        return

    # -- plumbing ---------------------------------------------------------------------------

    def _body(self) -> bytes:
        length = int(self.headers.get("Content-Length") or 0)
        return self.rfile.read(length) if length else b""

    def _send(
        self,
        status: int,
        payload: Any = None,
        headers: dict[str, str] | None = None,
        raw: bytes | None = None,
        head: bool = False,
    ) -> None:
        body = raw if raw is not None else (b"" if payload is None else json.dumps(payload).encode())
        self.send_response(status)
        self.send_header("Content-Type", "application/json" if raw is None else "application/octet-stream")
        self.send_header("Content-Length", str(len(body)))
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        self.end_headers()
        if not head:
            self.wfile.write(body)

    def _error(self, status: int, message: str, code: str | None = None) -> None:
        headers = {"X-Error-Message": message}
        if code:
            headers["X-Error-Code"] = code
        self._send(status, {"error": message}, headers)

    def _authorized(self) -> bool:
        auth = self.headers.get("Authorization", "")
        if auth.startswith("Bearer ") and auth[len("Bearer ") :] in self.fake.tokens:
            return True
        self._error(401, "Invalid credentials in Authorization header")
        return False

    def _route(self, method: str) -> None:
        url = urlsplit(self.path)
        with self.fake.lock:
            self.fake.requests.append((method, url.path))
        try:
            self._dispatch(method, url.path, parse_qs(url.query))
        except Exception as exc:  # noqa: BLE001 - report to the client, never kill the server
            self._error(500, f"fake hub error: {type(exc).__name__}: {exc}")

    def do_GET(self) -> None:
        self._route("GET")

    def do_HEAD(self) -> None:
        self._route("HEAD")

    def do_POST(self) -> None:
        self._route("POST")

    def do_DELETE(self) -> None:
        self._route("DELETE")

    def do_PUT(self) -> None:
        self._route("PUT")

    # -- routes -----------------------------------------------------------------------------

    def _dispatch(self, method: str, path: str, query: dict[str, list[str]]) -> None:
        fake = self.fake
        if method == "POST" and path == "/api/repos/create":
            return self._create_repo()
        if method == "POST" and path == "/api/validate-yaml":
            return self._validate_yaml()
        if method == "GET" and path == "/api/whoami-v2":
            return self._send(
                200, {"type": "user", "name": "tester", "auth": {"accessToken": {"role": "write"}}}
            )
        match = RESOLVE_RE.match(path)
        if match and method in ("GET", "HEAD"):
            return self._resolve(match["repo"], match["rev"], unquote(match["path"]), head=method == "HEAD")
        match = API_RE.match(path)
        if not match:
            return self._error(404, f"fake hub: no route {method} {path}")
        repo_id, action, rest = match["repo"], match["action"], unquote(match["rest"] or "")
        repo = fake.repos.get(repo_id)
        if repo is None:
            return self._error(404, f"Repository {repo_id} not found", "RepoNotFound")
        if action is None and method == "GET":
            return self._repo_info(repo_id, repo, "main")
        if action == "revision" and method == "GET":
            return self._repo_info(repo_id, repo, rest)
        if action == "refs" and method == "GET":
            return self._send(
                200,
                {
                    "branches": [
                        {"name": b, "ref": f"refs/heads/{b}", "targetCommit": c}
                        for b, c in repo.branches.items()
                    ],
                    "tags": [
                        {"name": t, "ref": f"refs/tags/{t}", "targetCommit": c} for t, c in repo.tags.items()
                    ],
                    "converts": [],
                },
            )
        if action == "tree" and method == "GET":
            return self._tree(repo, rest, query)
        if action == "paths-info" and method == "POST":
            return self._paths_info(repo, rest)
        if method in ("POST", "DELETE") and not self._authorized():
            return None
        if action == "preupload" and method == "POST":
            files = json.loads(self._body() or b"{}").get("files", [])
            return self._send(
                200,
                {
                    "files": [
                        {"path": f["path"], "uploadMode": "regular", "shouldIgnore": False, "oid": None}
                        for f in files
                    ]
                },
            )
        if action == "commit" and method == "POST":
            return self._commit(repo_id, repo, rest)
        if action == "branch" and method == "POST":
            return self._create_branch(repo, rest)
        if action == "tag" and method == "POST":
            return self._create_tag(repo, rest)
        if action == "tag" and method == "DELETE":
            if rest not in repo.tags:
                return self._error(404, f"Tag {rest} not found", "RevisionNotFound")
            del repo.tags[rest]
            return self._send(200, {})
        return self._error(404, f"fake hub: no route {method} {path}")

    def _create_repo(self) -> None:
        if not self._authorized():
            return
        body = json.loads(self._body() or b"{}")
        name, org = body["name"], body.get("organization") or "tester"
        repo_id = f"{org}/{name}"
        url = f"{self.fake.url}/{'datasets/' if body.get('type') == 'dataset' else ''}{repo_id}"
        with self.fake.lock:
            if repo_id in self.fake.repos:
                return self._send(409, {"error": "You already created this dataset repo", "url": url})
            private = bool(body.get("private")) or body.get("visibility") == "private"
            repo = Repo(repo_type=body.get("type") or "model", private=private)
            initial = {".gitattributes": b"*.parquet filter=lfs diff=lfs merge=lfs -text\n"}
            commit = _commit_id(None, initial, "initial commit")
            repo.commits[commit] = initial
            repo.branches["main"] = commit
            repo.log.append(commit)
            self.fake.repos[repo_id] = repo
        self._send(200, {"url": url, "name": repo_id, "id": repo_id})

    def _validate_yaml(self) -> None:
        """Like the hub: the README's front matter must be a YAML mapping."""
        content = json.loads(self._body() or b"{}").get("content", "")
        parts = content.split("---", 2)
        try:
            front = yaml.safe_load(parts[1]) if content.startswith("---") and len(parts) == 3 else {}
        except yaml.YAMLError as exc:
            return self._send(400, {"errors": [{"message": f"invalid YAML: {exc}"}], "warnings": []})
        if not isinstance(front, dict):
            return self._send(400, {"errors": [{"message": "front matter is not a mapping"}], "warnings": []})
        with self.fake.lock:
            self.fake.validated_cards.append(front)
        self._send(200, {"errors": [], "warnings": []})

    def _create_branch(self, repo: Repo, branch: str) -> None:
        body = json.loads(self._body() or b"{}")
        if branch in repo.branches:
            return self._send(409, {"error": f"Reference refs/heads/{branch} already exists"})
        start = body.get("startingPoint") or "main"
        commit = repo.resolve(start)
        if commit is None:
            return self._error(404, f"Invalid rev id: {start}", "RevisionNotFound")
        repo.branches[branch] = commit
        self._send(200, {})

    def _create_tag(self, repo: Repo, revision: str) -> None:
        body = json.loads(self._body() or b"{}")
        commit = repo.resolve(revision or "main")
        if commit is None:
            return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        tag = body["tag"]
        if tag in repo.tags:
            return self._send(409, {"error": f"Tag {tag} already exists"})
        repo.tags[tag] = commit
        self._send(200, {})

    def _commit(self, repo_id: str, repo: Repo, revision: str) -> None:
        lines = [json.loads(line) for line in self._body().splitlines() if line.strip()]
        branch = unquote(revision or "main")
        if branch not in repo.branches:
            return self._error(404, f"Invalid rev id: {branch}", "RevisionNotFound")
        with self.fake.lock:
            files = dict(repo.commits[repo.branches[branch]])
            message = ""
            for line in lines:
                key, value = line.get("key"), line.get("value") or {}
                if key == "header":
                    message = value.get("summary", "")
                elif key == "file":
                    content = value["content"]
                    files[value["path"]] = (
                        base64.b64decode(content) if value.get("encoding") == "base64" else content.encode()
                    )
                elif key in ("deletedFile", "deletedFolder"):
                    prefix = value["path"]
                    for path in [p for p in files if p == prefix or p.startswith(prefix.rstrip("/") + "/")]:
                        del files[path]
                elif key == "lfsFile":
                    return self._error(
                        400, "fake hub: LFS uploads are not supported (preupload says regular)"
                    )
            commit = _commit_id(repo.branches[branch], files, message)
            repo.commits[commit] = files
            repo.branches[branch] = commit
            repo.log.append(commit)
        self._send(
            200,
            {
                "success": True,
                "commitOid": commit,
                "commitUrl": f"{self.fake.url}/datasets/{repo_id}/commit/{commit}",
            },
        )

    def _repo_info(self, repo_id: str, repo: Repo, revision: str) -> None:
        commit = repo.resolve(revision or "main")
        if commit is None:
            return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        files = repo.commits[commit]
        self._send(
            200,
            {
                "_id": repo_id,
                "id": repo_id,
                "author": repo_id.split("/")[0],
                "sha": commit,
                "private": repo.private,
                "disabled": False,
                "gated": False,
                "downloads": 0,
                "likes": 0,
                "tags": [],
                "siblings": [{"rfilename": p, "size": len(b)} for p, b in sorted(files.items())],
                "lastModified": "2026-01-01T00:00:00.000Z",
                "createdAt": "2026-01-01T00:00:00.000Z",
            },
        )

    def _tree(self, repo: Repo, rest: str, query: dict[str, list[str]]) -> None:
        revision, _, prefix = rest.partition("/")
        commit = repo.resolve(revision)
        if commit is None:
            return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        recursive = query.get("recursive", ["false"])[0].lower() == "true"
        entries, folders = [], set()
        for path, data in sorted(repo.commits[commit].items()):
            if prefix and not path.startswith(prefix.rstrip("/") + "/"):
                continue
            relative = path[len(prefix.rstrip("/")) + 1 :] if prefix else path
            if not recursive and "/" in relative:
                folders.add((prefix.rstrip("/") + "/" if prefix else "") + relative.split("/")[0])
                continue
            entries.append(
                {"type": "file", "path": path, "size": len(data), "oid": hashlib.sha1(data).hexdigest()}
            )
        entries += [{"type": "directory", "path": f, "oid": "0" * 40, "size": 0} for f in sorted(folders)]
        self._send(200, entries)

    def _paths_info(self, repo: Repo, revision: str) -> None:
        commit = repo.resolve(revision)
        if commit is None:
            return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        raw = self._body().decode()
        body = json.loads(raw) if raw.startswith("{") else {k: v for k, v in parse_qs(raw).items()}
        paths = body.get("paths", [])
        files = repo.commits[commit]
        self._send(
            200,
            [
                {"type": "file", "path": p, "size": len(files[p]), "oid": hashlib.sha1(files[p]).hexdigest()}
                for p in paths
                if p in files
            ],
        )

    def _resolve(self, repo_id: str, revision: str, path: str, head: bool) -> None:
        repo = self.fake.repos.get(repo_id)
        if repo is None:
            return self._error(404, f"Repository {repo_id} not found", "RepoNotFound")
        commit = repo.resolve(revision)
        if commit is None:
            return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        files = repo.commits[commit]
        if path not in files:
            return self._error(404, f"Entry {path} not found", "EntryNotFound")
        data = files[path]
        etag = hashlib.sha1(data).hexdigest()
        self._send(200, raw=data, head=head, headers={"ETag": f'"{etag}"', "X-Repo-Commit": commit})
