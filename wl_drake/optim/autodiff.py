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
    """``value`` as floats, or as AutoDiffXd with derivatives ``jacobian @ dz`` when ``z`` is AutoDiffXd."""
    if z.dtype != object:
        return value
    return InitializeAutoDiff(value, jacobian @ ExtractGradient(z))
