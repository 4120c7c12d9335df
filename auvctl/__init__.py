"""auvctl: robust attitude control design for autonomous underwater vehicles.

Pipeline: linearize -> design smc | design mu -> analyze -> simulate -> report.
Method: ``docs/method.md`` (restated from the reference study).

Public API (imported on first use, so ``import auvctl`` stays cheap):

- :func:`load_run` (a run folder as a :class:`Run`: ``.plant()``, ``.controller()``,
  ``.simulate()``, ``.mu()``, ``.artifacts``; :mod:`auvctl.api`);
- :func:`load_study` (a study spec by path or built-in name; :mod:`auvctl.spec`);
- :func:`build_model` and :func:`trim` (the vehicle model and its trim at a partial
  operating point, e.g. ``trim(model, {"speed": 3.0})``);
- :func:`export_controller` (a designed controller as .mat, JSON or C99; :mod:`auvctl.export`).
"""

__version__ = "0.1.0"

#: public name -> module that defines it
_PUBLIC = {
    "load_run": "auvctl.api",
    "Run": "auvctl.api",
    "load_study": "auvctl.spec",
    "Study": "auvctl.spec",
    "build_model": "auvctl.vehicle.model",
    "trim": "auvctl.linearize",
    "export_controller": "auvctl.export",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'auvctl' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
