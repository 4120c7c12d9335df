"""Jinja2 rendering of the report: environment, number filters, page assembly.

Templates live in ``templates/`` (packaged as ``auvctl.templates``) and are
found by :func:`auvctl.package_data.data_folder` (the wheel's package data, the
clone's top-level folder) or else :func:`importlib.resources.files`, so an
installed auvctl (wheel, zip) finds them as well as a source checkout. The environment autoescapes
every template and uses :class:`jinja2.StrictUndefined`: a template that
names a variable its context does not define raises instead of printing an
empty string. Each chapter renders on its own, with exactly the variables its
context function returned, and the page template assembles them.

Figures are SVG documents embedded as ``data:image/svg+xml;base64`` URIs and
the stylesheet is inlined, so ``report.html`` is one file that opens offline;
its Content-Security-Policy forbids loading anything else and it contains no
script.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Iterable, Sequence
from importlib import resources

from jinja2 import BaseLoader, Environment, StrictUndefined, TemplateNotFound
from jinja2.loaders import split_template_path
from markupsafe import Markup

from ..package_data import data_folder
from .figure_pool import PendingFigure
from .section import RunData, Section, pole_text, poles_text

__all__ = ["ResourceLoader", "environment", "render_chapter", "render_page", "stage_status", "num", "vec", "data_uri",
           "CONTENT_SECURITY_POLICY"]

#: Nothing but inline styles and data: images may load (no script, no network).
CONTENT_SECURITY_POLICY = ("default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
                           "base-uri 'none'; form-action 'none'")


class ResourceLoader(BaseLoader):
    """Load templates from a package's resources (``importlib.resources.files``)."""

    def __init__(self, package: str = "auvctl.templates"):
        self.package = package

    def _root(self):
        head, _, name = self.package.partition(".")
        folder = data_folder(name) if head == "auvctl" and "." not in name else None
        return folder if folder is not None else resources.files(self.package)

    def get_source(self, environment, template):
        node = self._root()
        for piece in split_template_path(template):  # refuses '..' and absolute paths
            node = node.joinpath(piece)
        if not node.is_file():
            raise TemplateNotFound(template)
        return node.read_text(encoding="utf-8"), None, lambda: True

    def list_templates(self):
        return sorted(p.name for p in self._root().iterdir()
                      if p.is_file() and p.name.endswith((".j2", ".css")))


def num(value, spec: str = ".4g") -> str:
    """A number for a table cell: ``format(value, spec)``; None -> 'n/a', bool -> yes/no."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    text = format(v + 0.0, spec)  # + 0.0 prints -0.0 as 0
    if text.startswith("-") and not any(ch in "123456789" for ch in text.split("e")[0]):
        text = text[1:]  # a negative number that rounds to zero prints without its sign
    return text


def vec(values: Iterable, spec: str = ".4g") -> str:
    """``[a, b, c]`` with each entry through :func:`num`."""
    return "[" + ", ".join(num(v, spec) for v in values) + "]"


def data_uri(svg: str) -> str:
    """An SVG document as a ``data:image/svg+xml;base64,...`` URI (a figure still being drawn,
    :class:`~auvctl.report.figure_pool.PendingFigure`: its token, replaced when it is done)."""
    if isinstance(svg, PendingFigure):
        return "data:image/svg+xml;base64," + str(svg)
    return "data:image/svg+xml;base64," + base64.b64encode(svg.encode("utf-8")).decode("ascii")


def environment(package: str = "auvctl.templates") -> Environment:
    """The report's Jinja2 environment (autoescape on, StrictUndefined)."""
    env = Environment(loader=ResourceLoader(package), autoescape=True, undefined=StrictUndefined,
                      trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters.update(num=num, vec=vec, data_uri=data_uri, pole=pole_text, poles=poles_text,
                       short=lambda h, n=12: (h or "n/a")[:n])
    return env


def stage_status(pipeline: Sequence[str], registered: Sequence[str], rendered: Sequence[str]) -> list[dict]:
    """Each stage with its status: ``present``, ``missing`` (not in the run folder) or ``no section``."""
    names = list(pipeline) + [s for s in dict.fromkeys(list(registered) + list(rendered)) if s not in pipeline]
    return [{"name": n, "status": "present" if n in rendered else "missing" if n in registered else "no section"}
            for n in names]


def render_chapter(env: Environment, section: Section, run: RunData) -> tuple[Markup, dict]:
    """Render one section with the context its function returns; (html, context)."""
    ctx = section.context(run)
    return Markup(env.get_template(section.template).render(**ctx)), ctx


def render_page(run: RunData, sections: Sequence[Section], *, pipeline: Sequence[str],
                registered: Sequence[str], created: str, version: str, provenance: list[dict],
                renderer: dict, env: Environment | None = None) -> str:
    """The whole report as one HTML document.

    Parameters
    ----------
    run : RunData
        Study and verified artifacts.
    sections : sequence of Section
        The chapters to render, in order (those whose artifacts exist).
    pipeline : sequence of str
        Every pipeline stage, in order (the summary says which are present).
    registered : sequence of str
        Stages that have a report section in this version (a stage that has
        none is listed as such, not as missing).
    created : str
        Creation time (ISO 8601, UTC).
    version : str
        auvctl version.
    provenance : list of dict
        Appendix rows (see ``auvctl.stages.report``).
    renderer : dict
        Library versions of the renderer (jinja2, matplotlib).
    """
    env = env or environment()
    chapters, key_numbers, first_screen, first_screen_lines = [], [], None, []
    for number, section in enumerate(sections, 1):
        html, ctx = render_chapter(env, section, run)
        chapters.append({"number": number, "key": section.key, "title": section.title,
                         "stage": section.stage, "html": html})
        key_numbers.extend(ctx.get("key_numbers", []))
        first_screen = ctx.get("first_screen", first_screen)
        first_screen_lines.extend(ctx.get("first_screen_lines", []))
    stages = stage_status(pipeline, registered, [s.stage for s in sections])
    return env.get_template("report.html.j2").render(
        study_name=run.study.spec["name"], study_description=run.study.spec.get("description", ""),
        spec_path=str(run.study.path), spec_sha256=run.study.sha256,
        vehicle_name=run.study.vehicle["name"], created=created, version=version,
        chapters=chapters, key_numbers=key_numbers, first_screen=first_screen,
        first_screen_lines=first_screen_lines, stages=stages,
        provenance=provenance, renderer=renderer, appendix_number=len(chapters) + 1,
        csp=CONTENT_SECURITY_POLICY)
