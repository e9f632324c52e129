"""The FPL's linearisation as a function of its free parameters, against the built block.

Reference: ``Controller.linearize()`` (CasADi Jacobians of the step of the FPL
built from its blocks, with the ZOH of the impedance by ``LinearSystem.discretize``,
i.e. scipy's matrix exponential) at the same parameters.
"""

from __future__ import annotations

import numpy as np
import pytest
from fpl_reference import PERIOD, WEIGHTS, FPLSetup

from suspension_ocp.control.fpl_linear import FPL_TUNABLE, fpl_linear_family
from suspension_ocp.control.state_feedback import lqg
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
from suspension_ocp.synthesis.lqr import paper_lqr


@pytest.fixture(scope="module")
def setup():
    return FPLSetup()


@pytest.mark.parametrize("scale", [np.ones(7), np.array([0.3, 4.0, 2.5, 10.0, 0.2, 3.0, 2.0])])
def test_family_matches_the_built_fpl_linearisation(setup, scale):
    theta = setup.theta0 * scale
    got = [np.array(m) for m in setup.family(theta)]
    ref = setup.controller(theta).linearize()
    for name, g, r in zip("ABCD", got, (ref.A, ref.B, ref.C, ref.D), strict=True):
        r = np.asarray(r)
        assert g.shape == r.shape, name
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-10 * np.max(np.abs(r)), err_msg=name)


def test_the_parameters_carry_si_units():
    assert len(FPL_TUNABLE) == 7
    assert all(name.endswith("]") and " [" in name for name in FPL_TUNABLE)


def test_bad_blocks_are_refused(setup):
    with pytest.raises(ControllerError, match="gains must be a FuzzyPIDGains"):
        fpl_linear_family(setup.qc, lqg=setup.lqg, gains=setup.impedance, period=PERIOD)
    kf = discrete_kalman(setup.car, period=2 * PERIOD,
                         process_noise=road_velocity_intensity("C", 10.0))
    slow = lqg(setup.qc, lqr_result=paper_lqr(setup.car, **WEIGHTS), kalman_result=kf,
               period=2 * PERIOD)
    with pytest.raises(ControllerError, match="not at period"):
        fpl_linear_family(setup.qc, lqg=slow, gains=setup.gains, period=PERIOD)
    with pytest.raises(ControllerError, match="measured"):
        fpl_linear_family(setup.qc, lqg=setup.lqg, gains=setup.gains, period=PERIOD,
                          measured="no_such_output")
