"""The campaign command's fixed cost: what it imports, and the numpy Spearman correlation.

Issue 13: the campaign command paid ~2 s before its first simulation, mostly imports it
does not need (python-control and matplotlib through the design stages, scipy.signal
for one discretisation, scipy.stats for one rank correlation).
"""

import subprocess
import sys

import numpy as np
import pytest


def test_campaign_stage_import_is_light():
    # reference: a fresh interpreter's sys.modules after importing the campaign stage
    code = ("import sys, auvctl.stages.campaign, auvctl.stages.simulate; heavy = [m for m in "
            "('control', 'matplotlib', 'scipy.signal', 'scipy.stats') if m in sys.modules]; "
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def test_simulate_knows_the_design_artifact_names():
    # the constants in stages/simulate.py must be the design stage modules' own
    from auvctl.stages import design_lqr, design_mu, design_smc, simulate
    assert (simulate.SMC_MANIFEST, simulate.SMC_KIND) == (design_smc.MANIFEST, design_smc.KIND)
    assert (simulate.LQR_MANIFEST, simulate.LQR_KIND, simulate.LQR_SECTION) == \
        (design_lqr.MANIFEST, design_lqr.KIND, design_lqr.SECTION)
    assert (simulate.MU_MANIFEST, simulate.MU_KIND) == (design_mu.MANIFEST, design_mu.KIND)


@pytest.mark.parametrize("ties", [False, True])
def test_spearman_matches_scipy(ties):
    # second implementation: scipy.stats.spearmanr (average ranks for ties)
    from scipy import stats

    from auvctl.campaign.statistics import spearman
    rng = np.random.default_rng(7)
    x = rng.uniform(0.7, 1.3, 200)
    y = np.exp(x) + 0.3 * rng.standard_normal(200)
    if ties:
        x, y = np.round(x, 1), np.round(y, 1)
    assert spearman(x, y) == pytest.approx(stats.spearmanr(x, y).statistic, abs=1e-12)
    assert spearman(x, -x) == pytest.approx(-1.0, abs=1e-12)
