"""Field checks for the ``validate()`` methods of every parameter dataclass.

Each check raises ``ValueError("<field>: <problem>")``: the field's name relative to the object
being validated, then what is wrong, as the configuration loader (:mod:`wl_drake.site.loader`)
expects in order to name the whole field path.
"""

import math

MIN_POSITIVE = 1e-6
"""Smallest value of a quantity that must be positive (in its own units): a vanishing positive
value (a subnormal) would overflow the divisions downstream."""
INT32_MAX = 2**31 - 1
"""Largest integer a solver option or a seed takes: IPOPT, SNOPT, OSQP and Clarabel read integer
options as C ``int`` (32 bits), and Drake refuses a larger one with a traceback."""
MAX_ITERATIONS = 1_000_000
"""Largest iteration limit of one solve (-): the planner's 3000 solve a half of N = 100 in seconds; a
limit this far beyond it is a typo, not a plan that a longer search would find."""


def _value(obj, name: str):
    return getattr(obj, name)


def finite(obj, *names: str) -> None:
    """Each field is a finite number."""
    for name in names:
        v = _value(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{name}: must be a finite number, got {v!r}")


def positive(obj, *names: str) -> None:
    """Each field is > 0 and at least :data:`MIN_POSITIVE`."""
    finite(obj, *names)
    for name in names:
        v = _value(obj, name)
        if not v > 0.0:
            raise ValueError(f"{name}: must be > 0, got {v!r}")
        if v < MIN_POSITIVE:
            raise ValueError(f"{name}: must be >= {MIN_POSITIVE:g}, got {v!r}")


def positive_entries(obj, name: str) -> None:
    """Every entry of a list field is > 0 and at least :data:`MIN_POSITIVE`."""
    for i, v in enumerate(_value(obj, name)):
        if not v > 0.0:
            raise ValueError(f"{name}[{i}]: must be > 0, got {v!r}")
        if v < MIN_POSITIVE:
            raise ValueError(f"{name}[{i}]: must be >= {MIN_POSITIVE:g}, got {v!r}")


def nonnegative(obj, *names: str) -> None:
    """Each field is >= 0."""
    finite(obj, *names)
    for name in names:
        v = _value(obj, name)
        if not v >= 0.0:
            raise ValueError(f"{name}: must be >= 0, got {v!r}")


def in_range(obj, name: str, low: float, high: float, *, closed_high: bool = True) -> None:
    """``low <= field <= high`` (``< high`` when not ``closed_high``)."""
    finite(obj, name)
    v = _value(obj, name)
    if not (low <= v <= high) or (not closed_high and v == high):
        bracket = "]" if closed_high else ")"
        raise ValueError(f"{name}: must be in [{low:g}, {high:g}{bracket}, got {v!r}")


def below(obj, name: str, upper: float) -> None:
    """``field < upper``."""
    v = _value(obj, name)
    if not v < upper:
        raise ValueError(f"{name}: must be < {upper:.6g}, got {v!r}")


def integer_in(obj, name: str, low: int, high: int) -> None:
    """An integer field in ``[low, high]``."""
    v = _value(obj, name)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{name}: must be an integer, got {v!r}")
    if v < low:
        raise ValueError(f"{name}: must be {'> 0' if low == 1 else f'>= {low}'}, got {v!r}")
    if v > high:
        shown = f"{v!r}" if len(repr(v)) <= 24 else f"an integer of {len(str(abs(v)))} digits"
        raise ValueError(f"{name}: must be <= {high}, got {shown}")


def one_of(obj, name: str, choices) -> None:
    """The field is one of ``choices``."""
    v = _value(obj, name)
    if v not in choices:
        raise ValueError(f"{name}: must be one of {tuple(choices)}, got {v!r}")


def length(obj, name: str, n: int) -> None:
    """A list field of ``n`` entries."""
    v = _value(obj, name)
    if len(v) != n:
        raise ValueError(f"{name}: expected {n} values, got {len(v)}")
