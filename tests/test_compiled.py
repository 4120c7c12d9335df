"""The compiled twin of the vehicle rhs equals the reference rhs (auvctl.vehicle.compiled)."""

from dataclasses import replace

import numpy as np
import pytest

from auvctl.spec import load_study
from auvctl.vehicle.compiled import pack, vehicle_rhs
from auvctl.vehicle.model import build_model, rhs


def _models():
    nps = build_model(load_study("study").vehicle)
    remus = build_model(load_study("remus100_study").vehicle)
    explicit = replace(nps, explicit_added_mass_coriolis=True)
    return {"nps": nps, "remus": remus, "nps_explicit_CA": explicit}


@pytest.mark.parametrize("name", ["nps", "remus", "nps_explicit_CA"])
def test_compiled_rhs_equals_reference(name):
    # Reference: auvctl.vehicle.model.rhs (the tested, complex-step-safe implementation).
    model = _models()[name]
    P = pack(model)
    rng = np.random.default_rng(7)
    n = model.n_fins
    out = np.empty(12)
    for _ in range(50):
        x = np.concatenate([rng.normal(size=3), rng.normal(scale=0.4, size=3),
                            [2.0 + rng.normal(scale=0.5)], rng.normal(scale=0.3, size=5)])
        u = np.concatenate([rng.normal(scale=0.3, size=n), rng.normal(scale=100, size=6),
                            rng.normal(scale=0.3, size=3), rng.normal(scale=0.1, size=3)])
        ref = rhs(0.0, x, u, model)
        vehicle_rhs(x, u[:n], u[n:n + 6], u[n + 6:n + 9], u[n + 9:n + 12], P, out)
        assert np.allclose(out, ref, rtol=1e-12, atol=1e-12 * (1 + np.abs(ref).max()))


def test_compiled_rhs_pure_python_path_is_the_same_code():
    # numba's py_func is the undecorated Python function: same equations, no compiler.
    model = _models()["nps"]
    P = pack(model)
    x = np.zeros(12); x[6] = 3.0; x[4] = 0.1; x[10] = 0.05
    u = np.zeros(20); u[6] = 0.1; u[0] = -0.05
    a, b = np.empty(12), np.empty(12)
    vehicle_rhs(x, u[:8], u[8:14], u[14:17], u[17:20], P, a)
    vehicle_rhs.py_func(x, u[:8], u[8:14], u[14:17], u[17:20], P, b)
    assert np.allclose(a, b, rtol=1e-13, atol=1e-15)
    assert np.allclose(a, rhs(0, x, u, model), rtol=1e-12, atol=1e-15)


def test_numba_cache_folder_is_keyed_on_every_compiled_source():
    # numba keys a cached function on its own file only; closed_loop inlines compiled.vehicle_rhs_into, so the
    # cache folder carries a hash of every compiled module's source (reference: hashlib over the files here)
    import hashlib
    from pathlib import Path
    from auvctl.vehicle import compiled
    root = Path(compiled.__file__).resolve().parent.parent
    h = hashlib.sha256()
    for rel in compiled.COMPILED_SOURCES:
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    assert compiled._sources_key() == h.hexdigest()[:16]
    assert {"vehicle/compiled.py", "simulation/closed_loop.py"} <= set(compiled.COMPILED_SOURCES)
    every = {str(p.relative_to(root)) for p in root.rglob("*.py") if "@njit" in p.read_text(encoding="utf-8")}
    assert every <= set(compiled.COMPILED_SOURCES), every - set(compiled.COMPILED_SOURCES)
