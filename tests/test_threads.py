"""Thread pinning (auvctl.threads): the numerical libraries run with the configured threads.

The expected thread counts are what threadpoolctl (an independent inspector of the loaded
BLAS/OpenMP libraries) reports in a fresh interpreter after the CLI entry point ran.
"""

import json
import os
import subprocess
import sys

import pytest

from auvctl.threads import configured_threads

PROBE = ("import json, sys; from click.testing import CliRunner; from auvctl.cli import main; "
         "r = CliRunner().invoke(main, ['spec-reference']); import numpy, scipy.linalg; "
         "from threadpoolctl import threadpool_info; "
         "print(json.dumps({'exit': r.exit_code, 'output': r.output[-300:], "
         "'threads': [i['num_threads'] for i in threadpool_info()]}))")


def _probe(**env):
    base = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS") and k != "AUVCTL_THREADS"}
    res = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env={**base, **env},
                         timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_cli_pins_every_loaded_pool_to_one_thread():
    out = _probe()
    assert out["exit"] == 0 and out["threads"] and set(out["threads"]) == {1}


def test_override_and_bad_value():
    assert set(_probe(AUVCTL_THREADS="2")["threads"]) == {2}
    bad = _probe(AUVCTL_THREADS="many")
    assert bad["exit"] == 1 and "AUVCTL_THREADS must be a whole number" in bad["output"]


def test_configured_threads(monkeypatch):
    monkeypatch.setenv("AUVCTL_THREADS", "0")
    assert configured_threads() is None
    monkeypatch.setenv("AUVCTL_THREADS", "-1")
    with pytest.raises(ValueError, match="AUVCTL_THREADS"):
        configured_threads()
