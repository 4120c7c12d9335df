"""Study variants: the overrides of a variant merged into the study spec, and its errors named.

A study spec may hold ``variants``: named sets of overrides of the sections
:data:`VARIANT_SECTIONS` (the designs and the simulations). A variant's spec is the
study's spec with each override deep-merged into its section (:func:`deep_merge`:
mappings merge key by key, any other value, a list included, replaces the value it
overrides; ``null`` restores a key's default). The study's sections are taken with
their defaults filled in, so overriding one key of a default keeps its other keys.
The merged document is validated as a whole, like any study spec (:func:`auvctl.spec.load_study`), and each error it has
is named after the override that caused it (:func:`variant_error`): an error at or
inside an overridden key is reported at ``variants.<name>.overrides.<key path>``,
any other as ``variants.<name>: <key path>`` in the merged spec.

The same rule as Hydra's config composition (a later config overrides an earlier
one key by key, lists replaced whole) and Kustomize's strategic merge of overlays.
"""

from __future__ import annotations

import copy

from .errors import SpecError

__all__ = ["VARIANT_SECTIONS", "STUDY_ROW", "DERIVED_DROPPED", "deep_merge", "override_paths", "variant_error",
           "variant_document", "operating_point_override"]

#: the study sections a variant may override (read by the stages from design smc to compare)
VARIANT_SECTIONS = ("design_smc", "design_mu", "design_lqr", "simulate")
#: the sections a derived study (a variant, a sweep point, a schedule point) does not have: it runs
#: linearize .. compare only, so it has no variants, campaign, sweep or schedule of its own
DERIVED_DROPPED = ("variants", "campaign", "sweep", "schedule")
#: the name of the study's own rows beside its variants (so no variant may be called this)
STUDY_ROW = "study"


def deep_merge(base, override):
    """``override`` merged into ``base`` (neither is modified).

    Two mappings merge key by key (recursively); anything else in ``override``
    (a number, a text, a list, null) replaces the value of ``base``.

    >>> deep_merge({"a": {"b": 1, "c": [1, 2]}}, {"a": {"c": [3]}, "d": None})
    {'a': {'b': 1, 'c': [3]}, 'd': None}
    """
    if isinstance(base, dict) and isinstance(override, dict):
        out = copy.deepcopy(base)
        for key, value in override.items():
            out[key] = deep_merge(base[key], value) if key in base else copy.deepcopy(value)
        return out
    return copy.deepcopy(override)


def override_paths(override: dict, prefix: str = "") -> list[str]:
    """The key paths an override sets (its leaves; a nonempty mapping is descended into).

    >>> override_paths({"design_mu": {"weights": "actuator_aware", "actuator_aware": {"demand_margin": 0.8}}})
    ['design_mu.weights', 'design_mu.actuator_aware.demand_margin']
    """
    out = []
    for key, value in override.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            out += override_paths(value, path)
        else:
            out.append(path)
    return out


def _within(key: str, path: str) -> bool:
    return key == path or key.startswith((path + ".", path + "["))


def variant_document(raw: dict, spec: dict, overrides: dict) -> dict:
    """The study document of a variant, to be validated as a whole.

    ``raw`` is the study's YAML document and ``spec`` the same document validated
    (defaults filled in). The variant's document is ``raw`` without :data:`DERIVED_DROPPED`
    (a variant runs the stages linearize .. compare only), each overridden
    section being the study's validated section with the override merged in, so an
    override of one key of a default (``design_mu.performance_bound.log10_corner_freq``)
    keeps the default's other keys. ``overrides`` maps section names of
    :data:`VARIANT_SECTIONS` to the mapping of keys to override, or None (not overridden).
    """
    doc = {k: v for k, v in raw.items() if k not in DERIVED_DROPPED}
    for section in VARIANT_SECTIONS:
        if overrides.get(section) is not None:
            doc[section] = deep_merge(spec.get(section) or {}, overrides[section])
    return doc


def variant_error(name: str, overrides: dict, error: SpecError) -> SpecError:
    """An error of variant ``name``'s merged spec, named after the override that caused it."""
    paths = override_paths({k: v for k, v in overrides.items() if v is not None})
    key = str(error.key)
    detail = getattr(error, "detail", None)
    if any(_within(key, p) for p in paths):
        return SpecError(error.path, f"variants.{name}.overrides.{key}", error.expected, error.received,
                         detail=detail)
    note = "in the spec with the variant's overrides merged" + (f"; {detail}" if detail else "")
    return SpecError(error.path, f"variants.{name}: {key}", error.expected, error.received, detail=note)


def operating_point_override(operating_point: dict, speed: float, pitch: float) -> dict:
    """The override of a schedule point (:mod:`auvctl.schedule`): ``{"operating_point": {...}}``.

    The study's validated ``operating_point`` with its ``speed`` [m/s] and its trim pitch
    ``attitude[1]`` [rad] replaced (roll and heading kept). Not a variant override: a variant
    changes the designs and simulations at the study's operating point (:data:`VARIANT_SECTIONS`),
    a schedule point the operating point alone, and only these two keys.

    >>> operating_point_override({"speed": 3.0, "attitude": [0.0, 0.0, 0.1]}, 1.5, 0.05)
    {'operating_point': {'speed': 1.5, 'attitude': [0.0, 0.05, 0.1]}}
    """
    attitude = list(operating_point["attitude"])
    attitude[1] = float(pitch)
    return {"operating_point": {"speed": float(speed), "attitude": attitude}}
