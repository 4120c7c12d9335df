"""errors.SOLVER_ERRORS: what the design functions catch from the solvers, defined once.

Expected: the exception classes numpy 2 / slycot 0.7 / python-control 0.10.2 raise (their own class
hierarchies, checked here so that a library upgrade that moves one is noticed).
"""

import numpy as np
import pytest

from auvctl import errors


@pytest.mark.parametrize("exc", [np.linalg.LinAlgError("singular"), ValueError("x"), ArithmeticError("x")])
def test_solver_errors_catch_the_solvers_failures(exc):
    with pytest.raises(errors.SOLVER_ERRORS):
        raise exc


def test_slycot_errors_are_caught_and_a_missing_slycot_is_not():
    slycot = pytest.importorskip("slycot")
    import control
    assert issubclass(slycot.exceptions.SlycotArithmeticError, errors.SOLVER_ERRORS)
    assert issubclass(slycot.exceptions.SlycotParameterError, errors.SOLVER_ERRORS)
    assert not issubclass(control.ControlSlycot, errors.SOLVER_ERRORS)


def test_the_design_modules_share_the_one_tuple():
    from auvctl.design import estimator, lqr, smc
    assert smc.SOLVER_ERRORS is estimator.SOLVER_ERRORS is lqr.SOLVER_ERRORS is errors.SOLVER_ERRORS
