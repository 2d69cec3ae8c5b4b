"""The largest sizes of the studies (typo guards), apart from the jobs that use them.

The command line's parser reads them for its option ranges; holding them here keeps building the
parser from importing the jobs (figures, Dask, the simulator).
"""

import os

MAX_SEEDS = 1000
"""Largest ``--seeds``: each seed is one closed loop per tracker (about 10 s on the high-fidelity plant)."""
MAX_REPEATS = 100
"""Largest ``--repeats``: each is one closed loop per tracker and horizon."""
MAX_RUNS = 100_000
"""Largest ``--n`` (runs per controller): about 10 s each on the high-fidelity plant."""


def max_workers() -> int:
    """Largest ``--workers``: 4 per core (each is a process with its own Drake, ~0.3 GB)."""
    return 4 * (os.cpu_count() or 1)


__all__ = ["MAX_REPEATS", "MAX_RUNS", "MAX_SEEDS", "max_workers"]
