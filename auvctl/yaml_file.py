"""Reading YAML files safely: bounded size, nesting and node count; typed errors.

Only a regular file of at most :data:`MAX_SPEC_BYTES` is read (no device, fifo or
directory); PyYAML's safe loader parses it; the document's nesting and node count are
bounded. Every problem is a :class:`~auvctl.errors.SpecError` naming the file (and the line
of a syntax error), never echoing its content. Used for study and vehicle specs
(:mod:`auvctl.spec` re-exports :func:`read_yaml`) and for other user YAML files, such as a
Dask configuration file (:mod:`auvctl.campaign.executor`), which is why it lives below
both.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import yaml

from .errors import SpecError

__all__ = ["read_yaml", "MAX_SPEC_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_NODES"]

# Messages never echo the file's content (only, in the spec layer, the offending key and value of a
# YAML document that parsed, cut to 60 characters).

#: largest spec file read [bytes] (1 MiB; the built-in NPS AUV II vehicle spec is 13 kB)
MAX_SPEC_BYTES = 1 << 20
#: deepest nesting of YAML collections in a spec (the schemas need 6)
MAX_YAML_DEPTH = 32
#: most YAML nodes (scalars and collections, aliases counted at each use) in a spec
MAX_YAML_NODES = 200_000


#: libyaml's safe loader when PyYAML has it (8x faster, same documents), else the Python one
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _file_kind(mode) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a fifo (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _read_bounded(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_SPEC_BYTES (checked on the open descriptor)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise SpecError(path, "(file)", "an existing YAML file", "no such file") from None
    except OSError as exc:
        raise SpecError(path, "(file)", "a readable YAML file", exc.strerror or type(exc).__name__) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise SpecError(path, "(file)", "a regular file", _file_kind(st.st_mode))
        if st.st_size > MAX_SPEC_BYTES:
            raise SpecError(path, "(file)", f"a spec file of at most {MAX_SPEC_BYTES} bytes (1 MiB)",
                            f"{st.st_size} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(MAX_SPEC_BYTES + 1)
    finally:
        os.close(fd)
    if len(data) > MAX_SPEC_BYTES:
        raise SpecError(path, "(file)", f"a spec file of at most {MAX_SPEC_BYTES} bytes (1 MiB)",
                        "a file that grew while it was read")
    return data


def _check_shape(data, path):
    """Nesting depth and node count of a parsed document (iterative: no recursion)."""
    stack, nodes = [(data, 1)], 0
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if nodes > MAX_YAML_NODES:
            raise SpecError(path, "(document)", f"at most {MAX_YAML_NODES} YAML nodes", "more")
        if isinstance(node, (dict, list)):
            if depth > MAX_YAML_DEPTH:
                raise SpecError(path, "(document)", f"YAML collections nested at most {MAX_YAML_DEPTH} deep",
                                "deeper nesting")
            items = node.values() if isinstance(node, dict) else node
            stack.extend((v, depth + 1) for v in items)


def _kind_of(data) -> str:
    """What a value is, without its content (for documents that are not a mapping)."""
    if isinstance(data, str):
        return f"a text string ({len(data)} characters)"
    if isinstance(data, list):
        return f"a list of {len(data)} items"
    if data is None:
        return "an empty document"
    return f"a {type(data).__name__}"


def read_yaml(path: Path):
    """Read a YAML spec file safely (PyYAML's safe loader); every problem is a SpecError.

    Only a regular file of at most :data:`MAX_SPEC_BYTES` is read (no device, fifo
    or directory); the document must be a mapping nested at most
    :data:`MAX_YAML_DEPTH` deep. Messages name the file, the line of a syntax
    error and the kind of a wrong document, never its content.
    """
    path = Path(path)
    raw = _read_bounded(path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(path, "(file)", "UTF-8 text", f"undecodable bytes at offset {exc.start}") from None
    try:
        data = yaml.load(text, Loader=_LOADER)
    except RecursionError:
        raise SpecError(path, "(document)", f"YAML collections nested at most {MAX_YAML_DEPTH} deep",
                        "deeper nesting") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(document)"
        problem = getattr(exc, "problem", None) or "malformed YAML"
        raise SpecError(path, where, "well-formed YAML", f"a syntax error: {problem[:80]}") from None
    _check_shape(data, path)
    if not isinstance(data, dict):
        raise SpecError(path, "(document)", "a YAML mapping at the top level", _kind_of(data))
    return data
