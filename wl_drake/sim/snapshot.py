"""A copy of everything that evolves in a diagram's Context, to save and to restore (a shift's ``--resume``).

Every system keeps its run state in the Context (continuous, discrete and abstract state, numeric
parameters such as the high-fidelity plant's dump time), so a :class:`ContextSnapshot` of the
root context and a fresh diagram of the same build continue a run where it was saved. The
loggers' records are not in it: a shift drains them after every cycle.

One kind of value is not copied: an abstract state whose C++ type has no Python binding. The one
met is the MultibodyPlant's ``DiscreteStepMemory`` (what its discrete contact solver keeps of the
last step); a restored context keeps the fresh diagram's value there, so the multibody plant's first
step after a restore is solved as a first step, and a resumed run differs from an uninterrupted one
by that step's round-off rather than not at all.
"""

from __future__ import annotations

import copy
import pickle
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wl_drake.errors import UserError


@dataclass(frozen=True)
class NotCopied:
    """Stands in a snapshot for an abstract state value Python cannot read (its type's name)."""

    type_name: str


def _abstract_value(context, i: int):
    value = context.get_abstract_state(i)
    try:
        return copy.deepcopy(value.get_value())
    except RuntimeError as e:  # a C++ type without a Python binding (the module docstring)
        found = re.search(r"`(drake::Value<.*?>)`", str(e))
        return NotCopied(found.group(1) if found else type(value).__name__)


@dataclass
class ContextSnapshot:
    """Time, continuous state, discrete state groups, abstract state values and numeric parameters."""

    time: float
    continuous: np.ndarray
    discrete: list[np.ndarray] = field(default_factory=list)
    abstract: list[object] = field(default_factory=list)
    numeric_parameters: list[np.ndarray] = field(default_factory=list)


def take_snapshot(context) -> ContextSnapshot:
    """Copy the run state of a (root) ``context``."""
    return ContextSnapshot(
        time=float(context.get_time()),
        continuous=context.get_continuous_state_vector().CopyToVector(),
        discrete=[context.get_discrete_state(i).CopyToVector() for i in range(context.num_discrete_state_groups())],
        abstract=[_abstract_value(context, i) for i in range(context.num_abstract_states())],
        numeric_parameters=[
            context.get_numeric_parameter(i).CopyToVector() for i in range(context.num_numeric_parameter_groups())
        ],
    )


def restore_snapshot(context, snap: ContextSnapshot) -> None:
    """Write ``snap`` into a context of a diagram built the same way; ``ValueError`` when the shapes differ."""
    shape = (
        context.num_continuous_states(),
        context.num_discrete_state_groups(),
        context.num_abstract_states(),
        context.num_numeric_parameter_groups(),
    )
    saved = (len(snap.continuous), len(snap.discrete), len(snap.abstract), len(snap.numeric_parameters))
    if shape != saved:
        raise ValueError(
            f"the saved state has (continuous, discrete groups, abstract, parameter groups) = {saved}, "
            f"this diagram {shape}: it was saved from a different build (controller, plant, settings)"
        )
    context.SetTime(snap.time)
    context.SetContinuousState(snap.continuous)
    for i, v in enumerate(snap.discrete):
        context.SetDiscreteState(i, v)
    for i, v in enumerate(snap.abstract):
        if not isinstance(v, NotCopied):
            context.SetAbstractState(i, copy.deepcopy(v))
    for i, v in enumerate(snap.numeric_parameters):
        context.get_mutable_numeric_parameter(i).SetFromVector(v)


def save_object(obj, path: Path) -> None:
    """Pickle ``obj`` to ``path`` atomically (a crash mid-write leaves the previous file)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))
    tmp.replace(path)


def load_object(path: Path, what: str = "saved state"):
    """The object :func:`save_object` wrote (a file of this project's own making: pickle runs what a file
    holds, so never point it at one from elsewhere). A file that does not load, truncated by a full disk
    or overwritten, is a one-line :class:`~wl_drake.errors.UserError` naming it."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    try:
        return pickle.loads(data)
    except Exception:  # noqa: BLE001 - a truncated or foreign pickle fails in many ways (EOF, opcode, import, value)
        raise UserError(f"{path}: not a {what} written by wl-drake (truncated or corrupt: it does not load)") from None
