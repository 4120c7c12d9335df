"""What a report section is: the artifacts it needs, its template, its context function.

A :class:`Section` is rendered when every artifact it ``requires`` exists in the
run folder (each is read and verified by the report stage first); otherwise it
is left out. Its ``context`` function receives a :class:`RunData` (the study
and the verified artifacts) and returns the variables of its template; the
optional key ``key_numbers`` (a list of ``(label, value)`` strings) feeds the
summary box at the top of the report, the optional ``first_screen_lines`` (dicts
with ``text``, ``href``, ``chapter``) a line each on its first screen. See ``auvctl/report/__init__.py`` for how
a stage adds its section.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Section", "RunData", "as_complex", "pole_text", "poles_text", "sorted_poles"]


@dataclass(frozen=True)
class RunData:
    """Everything a context function may read.

    Attributes
    ----------
    study : auvctl.spec.Study
        The study the artifacts were made from (its hash is checked against
        every artifact's provenance before any section is rendered).
    out_dir : Path
        The run folder.
    artifacts : Mapping[str, auvctl.artifacts.Artifact]
        Verified artifacts by manifest file name (``"linearize.yaml"``).
    """

    study: object
    out_dir: Path
    artifacts: Mapping

    def __getitem__(self, manifest: str):
        return self.artifacts[manifest]


@dataclass(frozen=True)
class Section:
    """One chapter of the report.

    Attributes
    ----------
    key : str
        HTML id of the chapter (``[a-z0-9-]+``), also recorded in report.yaml.
    title : str
        Chapter heading.
    stage : str
        Pipeline stage whose results it shows (``"linearize"``, ``"design smc"``);
        the summary box lists the stages present and missing.
    requires : tuple of (manifest file name, artifact kind)
        The artifacts it needs; all must exist for the chapter to be rendered.
    template : str
        Template file in ``auvctl.templates`` (autoescaped, StrictUndefined).
    context : callable
        ``context(run: RunData) -> dict`` of template variables.
    spec_section : str or None
        The chapter of an optional stage that runs only when the spec has this
        section (``variants``): for a spec without it the chapter is not expected
        (not listed as missing) and an artifact left by an earlier spec is not read.
    """

    key: str
    title: str
    stage: str
    requires: tuple
    template: str
    context: Callable
    spec_section: str | None = None

    def asked(self, study) -> bool:
        """Whether ``study`` asks for the stage of this chapter (see ``spec_section``)."""
        return self.spec_section is None or study.spec.get(self.spec_section) is not None

    def available(self, out_dir: Path) -> bool:
        """True if every required manifest exists in ``out_dir`` (not yet verified)."""
        return all((Path(out_dir) / manifest).exists() for manifest, _ in self.requires)


def as_complex(p) -> complex:
    """A pole from any artifact spelling: complex, ``{re, im}`` or ``[re, im]``."""
    if isinstance(p, Mapping):
        return complex(float(p["re"]), float(p["im"]))
    if isinstance(p, (list, tuple)) and len(p) == 2:
        return complex(float(p[0]), float(p[1]))
    return complex(p)


def _clean(z: complex, tol: float = 1e-9) -> complex:
    """Drop an imaginary part below ``tol`` relative to |z| (round-off of a real pole)."""
    return complex(z.real, 0.0) if abs(z.imag) <= tol * max(1.0, abs(z)) else z


def pole_text(p, spec: str = ".4g") -> str:
    """``-0.2837+0.03511j``, or ``-0.2837`` for a real pole (|Im| <= 1e-9 max(1, |p|))."""
    z = _clean(as_complex(p))
    re = format(z.real + 0.0, spec)  # + 0.0 turns -0.0 into 0.0
    if z.imag == 0.0:
        return re
    return f"{re}{'+' if z.imag > 0 else '-'}{format(abs(z.imag), spec)}j"


def poles_text(poles: Iterable, spec: str = ".4g", tol: float = 1e-9) -> str:
    """Poles as text, a complex-conjugate pair written once as ``a ± bj``."""
    zs = [_clean(as_complex(p)) for p in poles]
    used = [False] * len(zs)
    out = []
    for i, z in enumerate(zs):
        if used[i]:
            continue
        used[i] = True
        if z.imag != 0.0:
            for j in range(i + 1, len(zs)):
                if not used[j] and abs(zs[j] - np.conj(z)) <= tol * max(1.0, abs(z)):
                    used[j] = True
                    out.append(f"{format(z.real + 0.0, spec)} ± {format(abs(z.imag), spec)}j")
                    break
            else:
                out.append(pole_text(z, spec))
        else:
            out.append(pole_text(z, spec))
    return ", ".join(out)


def sorted_poles(poles: Iterable) -> list[complex]:
    """Poles as complex numbers, slowest (largest real part) first, pairs together."""
    return sorted((as_complex(p) for p in poles), key=lambda z: (-z.real, -z.imag))
