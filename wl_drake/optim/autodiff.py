"""Python constraints with analytic gradients: values out of, and derivatives into, AutoDiffXd.

Drake calls a Python constraint with floats or with ``AutoDiffXd`` decision variables; the
constraints here evaluate in numpy on the values and hand back their analytic Jacobian through
the chain rule, so that no AutoDiff arithmetic runs in Python.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff


def values(z) -> np.ndarray:
    """The float values of ``z`` (floats or AutoDiffXd), as a flat array."""
    return ExtractValue(z).ravel() if z.dtype == object else np.asarray(z, dtype=float)


def chain(z, value: np.ndarray, jacobian: np.ndarray):
    """``value`` as floats, or as AutoDiffXd with derivatives ``jacobian @ dz`` when ``z`` is AutoDiffXd.

    The solvers call with ``dz`` the identity (the binding's own variables): the product is then
    ``jacobian`` itself, and skipping it matters for a large binding (1.9 ms of a 2.9 ms call for 59 knots'
    outline rows, 236 variables, 2026-12-24)."""
    if z.dtype != object:
        return value
    dz = ExtractGradient(z)
    if _is_identity(dz):
        return InitializeAutoDiff(value, jacobian)
    return InitializeAutoDiff(value, jacobian @ dz)


def _is_identity(a: np.ndarray) -> bool:
    n = a.shape[0]
    return a.shape == (n, n) and np.count_nonzero(a) == n and bool(np.all(a.diagonal() == 1.0))
