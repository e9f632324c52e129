"""models.linear.resolvent, the one batched (p I - A)^-1 B of the frequency analyses."""

from __future__ import annotations

import numpy as np
import scipy.signal

from suspension_ocp.models.linear import resolvent
from suspension_ocp.models.quarter_car import quarter_car


def test_the_resolvent_is_scipy_s_frequency_response_of_the_states():
    lin = quarter_car().linearize()
    w = np.geomspace(0.5, 500.0, 40)
    n = lin.A.shape[0]
    got = resolvent(lin.A, lin.E, 1j * w)
    assert got.shape == (w.size, n, lin.E.shape[1])
    for j in range(lin.E.shape[1]):
        for i in range(n):  # scipy's freqresp is single-output: state i of column j
            c = np.eye(n)[i:i + 1]
            _, h = scipy.signal.freqresp((lin.A, lin.E[:, j:j + 1], c, np.zeros((1, 1))), w)
            np.testing.assert_allclose(got[:, i, j], h, rtol=1e-9, atol=1e-14)
