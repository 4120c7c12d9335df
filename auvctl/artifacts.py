"""Artifacts: atomic writes, hashes, provenance, refusal of edited or stale inputs.

An artifact is a YAML manifest (structured results, readable by any YAML
reader) plus, optionally, data files next to it: an NPZ file of arrays (readable
with ``numpy.load``; it repeats the provenance as JSON under ``_provenance``),
other files the stage writes with it (the report's HTML page) and files it keeps
(the campaign's chunks). The manifest records:

- ``provenance``: artifact kind and schema version, the command, the spec path
  and the sha256 of its canonical content, the parameters, every parent
  artifact with the sha256 of its manifest file, auvctl version and git commit,
  library versions, creation time, and (``provenance.pipeline``) the stage's
  inputs record (see :mod:`auvctl.pipeline`);
- ``files``: the sha256 of each data file, by its path relative to the manifest;
- ``summary``: the stage's results;
- ``manifest_sha256``: the manifest's self-hash, the sha256 of the canonical JSON
  (:func:`canonical_hash`) of everything above, i.e. of the manifest as read back
  with ``yaml.safe_load`` without this key. A manifest whose content was edited
  (a number in its summary, a hash in its provenance) no longer matches it.

So every byte a result depends on is covered: the manifest by its self-hash,
each data file by its sha256 in the manifest, each parent by the sha256 of its
manifest file in the child. :func:`read_artifact` verifies all three, recursively
through the parents, and refuses the first mismatch with an
:class:`~auvctl.errors.IntegrityError` naming the file. A manifest without a
self-hash (written by an older auvctl) is refused too: rerun the stage.

Writes go through :func:`auvctl.atomic.write_files`: every file is staged as a
fsynced temporary, then the data files and last the manifest are renamed into
place, so an OS error (disk full, read-only folder) leaves the previous
artifact as it was and no temporary behind, and a kill can at worst leave new
data next to an old manifest, which its hashes then refuse.
"""

from __future__ import annotations

import contextvars
import copy
import datetime as _dt
import hashlib
import importlib.metadata
import io
import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from . import __version__
from .atomic import atomic_write_bytes, write_files
from .errors import ArtifactError, IntegrityError

__all__ = [
    "SCHEMA_VERSION",
    "MANIFEST_HASH_KEY",
    "PIPELINE_RECORD",
    "atomic_write_bytes",
    "file_sha256",
    "canonical_hash",
    "library_versions",
    "make_provenance",
    "write_artifact",
    "read_artifact",
    "load_manifest",
    "manifest_problem",
    "load_yaml",
    "MANIFEST_MAX_BYTES",
    "manifest_hash",
    "verify_manifest",
    "Artifact",
    "provenance_chain",
    "to_plain",
    "fval",
]

SCHEMA_VERSION = 1

#: top-level manifest key of the manifest's self-hash
MANIFEST_HASH_KEY = "manifest_sha256"

#: Set by the pipeline while a stage runs: the stage's inputs record (spec-section,
#: vehicle and parent hashes), stored in the provenance for up-to-date checks.
PIPELINE_RECORD: contextvars.ContextVar = contextvars.ContextVar("auvctl_pipeline_record", default=None)


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@lru_cache(maxsize=1)
def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        if out.returncode != 0:
            return None
        commit = out.stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, timeout=5)
        return commit + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _version(dist: str):
    """A library's version: its ``__version__`` if already imported, else the installed
    distribution's metadata (importing python-control to read it costs about 1 s)."""
    mod = sys.modules.get(dist)
    if mod is not None and getattr(mod, "__version__", None):
        return mod.__version__
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
        return None


@lru_cache(maxsize=1)
def library_versions() -> dict:
    return {"python": platform.python_version(), "numpy": np.__version__,
            "scipy": _version("scipy"), "control": _version("control"), "slycot": _version("slycot")}


def to_plain(obj):
    """Convert numpy scalars/arrays and tuples into YAML/JSON-friendly python objects."""
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_plain(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else (str(v))
    if isinstance(obj, complex) or isinstance(obj, np.complexfloating):
        return {"re": float(obj.real), "im": float(obj.imag)}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def fval(v) -> float:
    """A recorded number (see :func:`to_plain`) as float; NaN for None or the strings artifacts use for non-finite values."""
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def make_provenance(kind: str, command: str, study, parameters: dict, parents=()) -> dict:
    """The provenance record of an artifact.

    ``study`` is an :class:`auvctl.spec.Study` (or None); ``parents`` are paths
    of parent manifests (their current sha256 is recorded).
    """
    rec = {
        "kind": kind,
        "schema_version": SCHEMA_VERSION,
        "command": command,
        "spec": None if study is None else {
            "path": str(study.path),
            "sha256": study.sha256,
            "vehicle_path": str(study.vehicle_path),
            "vehicle_sha256": canonical_hash(study.vehicle),
        },
        "parameters": to_plain(parameters),
        "parents": [
            {"kind": _manifest_kind(p), "path": str(Path(p).resolve()), "sha256": file_sha256(p)}
            for p in parents
        ],
        "tool": {"auvctl": __version__, "git_commit": _git_commit()},
        "libraries": library_versions(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    if PIPELINE_RECORD.get() is not None:
        rec["pipeline"] = PIPELINE_RECORD.get()
    return rec


#: libyaml's parser when PyYAML was built with it (10-30x faster on manifests; same safe constructors)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def load_yaml(text: str):
    """Parse YAML text with the safe constructors (libyaml's parser where available)."""
    return yaml.load(text, Loader=_YAML_LOADER)  # noqa: S506 - a safe loader


def canonical_hash(obj) -> str:
    """sha256 of canonical JSON (sorted keys, no whitespace) of a plain object."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _manifest_kind(path) -> str | None:
    try:
        return load_yaml(Path(path).read_text())["provenance"]["kind"]
    except Exception:  # noqa: BLE001 - a parent that cannot be read is reported on read
        return None


def manifest_hash(doc: dict) -> str:
    """The self-hash of a manifest: sha256 of the canonical JSON of ``doc`` without its own hash key."""
    return canonical_hash({k: v for k, v in doc.items() if k != MANIFEST_HASH_KEY})


def _manifest_bytes(doc: dict) -> bytes:
    """The manifest's YAML text, its self-hash (of the content as read back) appended."""
    dump = lambda d: yaml.dump(d, Dumper=_YAML_DUMPER, sort_keys=False, default_flow_style=None, width=100)
    doc = dict(doc)
    doc.pop(MANIFEST_HASH_KEY, None)
    doc[MANIFEST_HASH_KEY] = manifest_hash(load_yaml(dump(doc)))
    return dump(doc).encode("utf-8")


def write_artifact(manifest_path, provenance: dict, summary: dict, arrays: dict | None = None, *,
                   files: dict | None = None, keep=()) -> Path:
    """Write an artifact: its data files, then its manifest, all or nothing (see the module docstring).

    Parameters
    ----------
    manifest_path : path
        The manifest (``<stage>.yaml``); the arrays go to the ``.npz`` of the same stem.
    provenance, summary : dict
    arrays : dict, optional
        Arrays of the NPZ file.
    files : dict, optional
        Other files written with the artifact, ``{name: bytes}`` (name relative to the
        manifest's folder), e.g. the report's HTML page.
    keep : sequence of paths
        Existing files the artifact is made of (e.g. the campaign's chunks): their
        sha256 is recorded and verified like that of the other data files.
    """
    manifest_path = Path(manifest_path)
    folder = manifest_path.parent
    # parents are recorded relative to the manifest's folder, so a run folder can be moved
    provenance = dict(provenance)
    provenance["parents"] = [
        {**p, "path": os.path.relpath(Path(p["path"]).resolve(), folder.resolve())}
        for p in provenance.get("parents") or []
    ]
    digests, writes = {}, []
    if arrays:
        buf = io.BytesIO()
        payload = {k: np.asarray(v) for k, v in arrays.items()}
        payload["_provenance"] = np.array(json.dumps(provenance, sort_keys=True))
        np.savez(buf, **payload)
        writes.append((manifest_path.with_suffix(".npz"), buf.getvalue()))
    for name, data in (files or {}).items():
        writes.append((folder / name, data))
    for path, data in writes:
        digests[os.path.relpath(path, folder)] = hashlib.sha256(data).hexdigest()
    for path in keep:
        digests[os.path.relpath(Path(path).resolve(), folder.resolve())] = file_sha256(path)
    doc = {"provenance": provenance, "files": digests, "summary": to_plain(summary)}
    writes.append((manifest_path, _manifest_bytes(doc)))
    write_files(writes)
    return manifest_path


@dataclass
class Artifact:
    """A verified artifact: its manifest, and its arrays loaded on demand."""

    path: Path
    manifest: dict
    _arrays: dict | None = field(default=None, repr=False)

    @property
    def kind(self) -> str:
        return self.manifest["provenance"]["kind"]

    @property
    def provenance(self) -> dict:
        return self.manifest["provenance"]

    @property
    def summary(self) -> dict:
        return self.manifest.get("summary") or {}

    @property
    def arrays(self) -> dict:
        """The arrays of the artifact's own NPZ file (``<stem>.npz``), without ``_provenance``."""
        if self._arrays is None:
            out = {}
            name = self.path.with_suffix(".npz").name
            if name in (self.manifest.get("files") or {}):
                with np.load(self.path.parent / name, allow_pickle=False) as z:
                    out.update({k: z[k] for k in z.files if k != "_provenance"})
            self._arrays = out
        return self._arrays

    @property
    def sha256(self) -> str:
        return file_sha256(self.path)


def load_manifest(path) -> dict:
    """The manifest of an artifact, parsed but NOT verified (use read_artifact to verify)."""
    return _load_manifest(Path(path))


#: manifests larger than this are refused before they are parsed [bytes]
MANIFEST_MAX_BYTES = 64 << 20


def manifest_problem(doc) -> str | None:
    """What makes a parsed document structurally not an artifact manifest (None if it is one).

    Checks the fields that reading an artifact indexes (provenance.kind, provenance.parents[].path
    and .sha256, files, summary), so a malformed manifest gives one line instead of a traceback.
    """
    if not isinstance(doc, dict) or not isinstance(doc.get("provenance"), dict):
        return "no provenance record (not an auvctl artifact)"
    prov = doc["provenance"]
    if not isinstance(prov.get("kind"), str):
        return f"provenance.kind: expected a text string, got {type(prov.get('kind')).__name__}"
    parents = prov.get("parents")
    if parents is not None and not (isinstance(parents, list) and all(
            isinstance(q, dict) and isinstance(q.get("path"), str) and isinstance(q.get("sha256"), str)
            for q in parents)):
        return "provenance.parents: expected a list of mappings with path and sha256 (text)"
    files = doc.get("files")
    if files is not None and not (isinstance(files, dict) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in files.items())):
        return "files: expected a mapping of file names to sha256 (text)"
    if "summary" in doc and not isinstance(doc["summary"], (dict, type(None))):
        return f"summary: expected a mapping, got {type(doc['summary']).__name__}"
    return None


_PARSED: dict = {}


def _parsed_manifest(path: Path):
    """The parsed manifest, cached per process by the sha256 of its bytes (so any edit is seen): a
    pipeline check parses each manifest once instead of once per descendant. A copy is returned."""
    data = path.read_bytes()
    key = hashlib.sha256(data).digest()
    if key not in _PARSED:
        if len(_PARSED) > 256:
            _PARSED.clear()
        _PARSED[key] = load_yaml(data.decode("utf-8"))
    return copy.deepcopy(_PARSED[key])


def _load_manifest(path: Path) -> dict:
    if not path.exists():
        raise ArtifactError(f"{path}: no such artifact (run the stage that makes it first)")
    try:
        if not path.is_file():
            raise ArtifactError(f"{path}: not an artifact manifest (not a regular file)")
        if path.stat().st_size > MANIFEST_MAX_BYTES:
            raise ArtifactError(f"{path}: not an artifact manifest (larger than {MANIFEST_MAX_BYTES >> 20} MiB)")
        doc = _parsed_manifest(path)
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as exc:
        raise ArtifactError(f"{path}: not a readable artifact manifest (malformed YAML)") from exc
    except OSError as exc:
        raise ArtifactError(f"{path}: cannot read the artifact manifest ({exc.strerror or exc})") from exc
    problem = manifest_problem(doc)
    if problem is not None:
        if problem.startswith("no provenance"):
            raise ArtifactError(f"{path}: not an auvctl artifact (no provenance record)")
        raise ArtifactError(f"{path}: malformed artifact manifest: {problem}")
    return doc


def verify_manifest(path, doc: dict) -> None:
    """Check a parsed manifest against its self-hash (``manifest_sha256``).

    Raises
    ------
    IntegrityError
        No self-hash, or the content differs from the one it was written with.
    """
    recorded = doc.get(MANIFEST_HASH_KEY)
    if not isinstance(recorded, str):
        raise IntegrityError(f"{path}: has no {MANIFEST_HASH_KEY} (written by an older auvctl, or the key "
                             f"was removed), so its content cannot be verified; rerun the stage")
    try:
        actual = manifest_hash(doc)
    except (TypeError, ValueError):  # a value JSON has no form for (e.g. an unquoted date added by hand)
        actual = "not hashable"
    if actual != recorded:
        raise IntegrityError(
            f"{path}: its content was edited after it was written ({MANIFEST_HASH_KEY} {recorded[:12]}... "
            f"recorded, {actual[:12]}... for the content on disk); rerun the stage")


def read_artifact(path, kind: str | None = None, _seen=None) -> Artifact:
    """Read and verify an artifact.

    Raises
    ------
    ArtifactError
        Missing, malformed, or of another kind than ``kind``.
    IntegrityError
        The manifest (self-hash), a data file, or a parent (recursively) no
        longer matches its recorded hash; the message names the file.
    """
    path = Path(path)
    doc = _load_manifest(path)
    verify_manifest(path, doc)
    prov = doc["provenance"]
    if kind is not None and prov["kind"] != kind:
        raise ArtifactError(f"{path}: expected a '{kind}' artifact, got a '{prov['kind']}' artifact")
    if prov.get("schema_version") != SCHEMA_VERSION:
        raise ArtifactError(f"{path}: artifact schema version {prov.get('schema_version')} is not "
                            f"supported (this auvctl reads version {SCHEMA_VERSION}); rerun the stage")
    for name, digest in (doc.get("files") or {}).items():
        data = path.parent / name
        if not data.exists():
            raise IntegrityError(f"{path}: its data file {data} is missing; rerun the stage")
        if file_sha256(data) != digest:
            raise IntegrityError(
                f"{path}: its data file {data} changed after it was written (sha256 differs); "
                f"rerun the stage")
    seen = set() if _seen is None else _seen
    for parent in prov.get("parents") or []:
        ppath = path.parent / parent["path"]
        if not ppath.exists():
            raise IntegrityError(f"{path}: its parent {ppath} ({parent.get('kind')}) is missing; "
                                     f"rerun the stages")
        if file_sha256(ppath) != parent["sha256"]:
            raise IntegrityError(
                f"{path}: its parent {ppath} ({parent.get('kind')}) changed after {path.name} was "
                f"written (sha256 {parent['sha256'][:12]}... recorded, "
                f"{file_sha256(ppath)[:12]}... on disk); rerun the stages from {parent.get('kind')}")
        if str(ppath.resolve()) not in seen:
            seen.add(str(ppath.resolve()))
            read_artifact(ppath, _seen=seen)
    return Artifact(path, doc)


def provenance_chain(path) -> list[dict]:
    """The artifact and its ancestors, depth first: dicts with path, kind, sha256, created."""
    out, stack, seen = [], [(Path(path), 0)], set()
    while stack:
        p, depth = stack.pop()
        if str(p.resolve()) in seen:
            continue
        seen.add(str(p.resolve()))
        doc = _load_manifest(p)
        prov = doc["provenance"]
        out.append({"path": str(p), "depth": depth, "kind": prov["kind"], "sha256": file_sha256(p),
                    "created": prov.get("created"), "command": prov.get("command"),
                    "tool": prov.get("tool"), "spec": prov.get("spec")})
        for parent in reversed(prov.get("parents") or []):
            stack.append((p.parent / parent["path"], depth + 1))
    return out
