"""The fully expanded study spec (``auvctl init``): every key with its value, each
commented with its unit, meaning and default from the schema.

The text is produced from a validated :class:`auvctl.spec.Study` (whose spec has
every default filled in), walking :data:`auvctl.spec.STUDY_SCHEMA` beside it, so
the written file loads back to the same validated spec (``tests/test_cli_init.py``).
Values are written by PyYAML (flow style for scalars, vectors and matrices, so
quoting is PyYAML's); comments are inline (``key: value  # [unit] meaning; default: x``).
"""

from __future__ import annotations

import yaml

from . import schema as s
from .spec import DEFAULTED_SECTIONS, STUDY_SCHEMA

__all__ = ["yaml_flow", "default_text", "expanded_study_text"]


def yaml_flow(value) -> str:
    """``value`` as one line of YAML (flow style), e.g. ``[0.0, 0.0, 0.0]``, ``1.0e-09``, ``null``."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9, allow_unicode=True, sort_keys=False)
    return text.removesuffix("\n...\n").strip()


def default_text(row: s.ReferenceRow) -> str:
    """The default of a :class:`auvctl.schema.ReferenceRow` as the spec reference and the comments say it."""
    if row.default is s.REQUIRED:
        return "required"
    text = yaml_flow(row.default)
    if row.section_default is not s.REQUIRED:
        text += f" ({yaml_flow(row.section_default)} when {row.section} is absent)"
    return text


def _inner(node):
    return node.node if isinstance(node, s.Optional) else node


def _comment(node, name: str, inherited=s.REQUIRED, parent: str = "") -> str:
    """``[unit] meaning; default: x`` for a schema node (empty parts left out).

    ``inherited``: the key's value in its enclosing record's default (``parent``), if any.
    """
    inner = _inner(node)
    parts = []
    unit = getattr(inner, "unit", "-")
    if unit not in ("-", ""):
        parts.append(f"[{unit}]")
    doc = getattr(inner, "doc", "") or ""
    if doc:
        parts.append(doc)
    if isinstance(inner, s.Choice):
        parts.append("one of " + ", ".join(yaml_flow(o) for o in inner.options))
    if isinstance(node, s.Optional):
        d = node.default
        if (isinstance(d, dict) and d) or name in DEFAULTED_SECTIONS:
            parts.append("optional (defaults below)")
        elif d is None and isinstance(inner, s.Record):
            parts.append(f"optional section (absent: no {name})")
        else:
            parts.append(f"default: {yaml_flow(d)}")
            if inherited is not s.REQUIRED and inherited != d:
                parts[-1] += f" ({yaml_flow(inherited)} when {parent} is absent)"
    elif inherited is not s.REQUIRED:
        parts.append(f"required when {parent} is given; {yaml_flow(inherited)} when it is absent")
    else:
        parts.append("required")
    return _join(parts)


def _join(parts) -> str:
    if parts and parts[0].startswith("[") and len(parts) > 1:
        parts = [f"{parts[0]} {parts[1]}"] + parts[2:]
    return "; ".join(parts).replace("\n", " ")


def _line(indent: int, key: str, value_text: str, comment: str) -> str:
    head = f"{' ' * indent}{key}:" + (f" {value_text}" if value_text else "")
    return f"{head}  # {comment}" if comment else head


def _block(node, value, indent: int, name: str) -> list[str]:
    """Lines of a record/map/list value (below its key)."""
    inner = _inner(node)
    lines = []
    if isinstance(inner, s.Record) and isinstance(value, dict):
        d = node.default if isinstance(node, s.Optional) and isinstance(node.default, dict) else {}
        for key, child in inner.fields.items():
            lines += _entry(child, key, value.get(key), indent, inherited=d.get(key, s.REQUIRED), parent=name)
        return lines
    if isinstance(inner, s.MapOf) and isinstance(value, dict):
        for key, item in value.items():
            lines += _entry(inner.value, key, item, indent, comment=False)
        return lines
    if isinstance(inner, s.ListOf) and isinstance(inner.item, s.Record) and isinstance(value, list):
        for item in value:
            item_lines = _block(inner.item, item, indent + 2, name)
            if item_lines:
                first = item_lines[0]
                item_lines[0] = " " * indent + "- " + first[indent + 2:]
            lines += item_lines
        return lines
    raise ValueError(f"no block form for {name}")  # pragma: no cover - guarded by _is_block


def _is_block(node, value) -> bool:
    inner = _inner(node)
    if isinstance(inner, (s.Record, s.MapOf)) and isinstance(value, dict) and value:
        return True
    return isinstance(inner, s.ListOf) and isinstance(inner.item, s.Record) and isinstance(value, list) and value


def _entry(node, key: str, value, indent: int, comment: bool = True, inherited=s.REQUIRED,
           parent: str = "") -> list[str]:
    text = _comment(node, key, inherited, parent) if comment else ""
    if _is_block(node, value):
        return [_line(indent, key, "", text)] + _block(node, value, indent + 2, key)
    return [_line(indent, key, yaml_flow(value), text)]


def expanded_study_text(study, source: str) -> str:
    """The YAML text of ``study``'s validated spec with every key and a comment on each.

    Parameters
    ----------
    study : auvctl.spec.Study
        A loaded (validated) study; its spec holds every default.
    source : str
        What it was expanded from (named in the header comment).
    """
    from . import __version__
    head = [f"# Study spec expanded by auvctl {__version__} from {source}: every key with its value.",
            "# Each comment gives [unit] meaning; default (the value the key takes when it is absent).",
            "# Keys can be deleted to fall back to their defaults; `auvctl spec-reference` lists them all.",
            ""]
    body = []
    for key, node in STUDY_SCHEMA.fields.items():
        if key in ("operating_point", "linearize") or (body and _is_block(node, study.spec.get(key))):
            body.append("")
        body += _entry(node, key, study.spec.get(key), 0)
    return "\n".join(head + body) + "\n"
