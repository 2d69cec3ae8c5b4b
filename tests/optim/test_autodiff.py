"""Analytic Jacobians handed to Drake through AutoDiffXd (wl_drake.optim.autodiff)."""

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from wl_drake.optim.autodiff import chain

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("n", [1, 5, 40])
def test_chain_carries_the_jacobian_through_any_derivatives_of_its_input(n):
    rng = np.random.default_rng(n)
    value, J = rng.normal(size=3), rng.normal(size=(3, n))
    x = rng.normal(size=n)
    for dz in (np.eye(n), rng.normal(size=(n, 2 * n)), np.eye(n)[:, ::-1], 2.0 * np.eye(n)):
        out = chain(InitializeAutoDiff(x, dz), value, J)
        np.testing.assert_array_equal(ExtractValue(out).ravel(), value)
        np.testing.assert_allclose(ExtractGradient(out), J @ dz, atol=1e-12)


def test_chain_of_floats_is_the_value():
    value = np.array([1.0, 2.0])
    assert chain(np.zeros(3), value, np.ones((2, 3))) is value
