"""The condensed predictions of the tracking QP: ``x_e(i) = Phi_i x_e(0) + Gamma_i U`` over one horizon."""

from __future__ import annotations

import numpy as np


class Condenser:
    """The stacked predictions ``E = [Phi x_e(0) | Gamma]`` of one horizon, shape (N+1, n, 1 + N m).

    Row block i holds ``x_e(i) = Phi_i x_e(0) + Gamma_i U`` with ``Phi_{i+1} = A_i Phi_i`` and
    ``Gamma_{i+1} = A_i Gamma_i + [0 .. B_i .. 0]``. The free response rides along as
    column 0, so each step of the recursion is one small matrix product on the first
    1 + i m columns (the rest of row block i is zero: causality). The buffer and its views
    are made once; per step only their values change.
    """

    def __init__(self, N: int, n: int, m: int = 2):
        self.E = np.zeros((N + 1, n, 1 + N * m))
        self._x0 = self.E[0, :, 0]
        self._steps = [(self.E[i, :, : 1 + i * m], self.E[i + 1, :, : 1 + i * m]) for i in range(N)]
        # B_i sits at row block i + 1, columns 1 + i m .. 1 + (i + 1) m: all placed in one
        # assignment (the recursion never writes those columns of that row block).
        self._b_rows = np.repeat(np.arange(1, N + 1), m).reshape(N, m)
        self._b_cols = 1 + np.arange(N * m).reshape(N, m)

    def __call__(self, A: np.ndarray, B: np.ndarray, x0: np.ndarray, c: np.ndarray | None = None) -> np.ndarray:
        """``E`` for ``x_e(i+1) = A_i x_e(i) + B_i u_e(i) + c_i`` (``c`` (N, n): a known affine term, riding
        with the free response in column 0; None: zero)."""
        self._x0[:] = x0
        self.E[self._b_rows, :, self._b_cols] = B.transpose(0, 2, 1)
        if c is None:
            for a, (src, dst) in zip(A, self._steps):
                np.matmul(a, src, out=dst)
        else:
            for a, ci, (src, dst) in zip(A, c, self._steps):
                np.matmul(a, src, out=dst)
                dst[:, 0] += ci
        return self.E
