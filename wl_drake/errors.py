"""Errors that reach the user as one line on stderr, with the exit code they imply, and the interrupts."""

import contextlib
import signal
import threading


class UserError(Exception):
    """Bad input from the user (a file, an argument): one-line message, exit code 2."""

    exit_code = 2


class PlanningError(Exception):
    """The planner found no plan from its initial guess: exit code 3."""

    exit_code = 3


class SimulationError(Exception):
    """The closed loop could not be simulated to the end (the plant's integrator gave up): exit code 5."""

    exit_code = 5


# ---------------------------------------------------------------------------
# Interrupts: SIGINT (Ctrl-C) and SIGTERM (kill, timeout) end every command the same way
# ---------------------------------------------------------------------------

INTERRUPT_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that ask a command to stop: cleaned up, one line, exit code 128 + the signal's number."""

_pending: list[int] = []
"""The interrupts received inside :func:`interrupts_raised` (signal numbers, in order)."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: exit code 128 + its number (130, 143), the shells' convention.

    A :class:`KeyboardInterrupt`, so that every cleanup written for a Ctrl-C (a staging folder
    removed, a Dask cluster closed) runs for a SIGTERM too.
    """

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    @property
    def message(self) -> str:
        """The one line's text after ``wl-drake: error: ``."""
        return "interrupted" if self.signum == signal.SIGINT else f"terminated ({signal.Signals(self.signum).name})"


def _record_and_raise(signum, frame) -> None:
    _pending.append(int(signum))
    raise Interrupted(signum)


def pending_interrupt() -> int | None:
    """The signal number of the first interrupt received inside :func:`interrupts_raised`, or None."""
    return _pending[0] if _pending else None


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` when an interrupt is pending.

    Called wherever a solver's exception or failed result would be booked as a failure (a
    tracker step, a planned half, a replan, a sweep's run): the interrupt raised inside a
    Python callback of a solver (a constraint evaluator) need not come back as itself (Drake's
    SNOPT wrapper turns it into a RuntimeError), and then only the record the handler made
    tells it from a real failure.
    """
    if _pending:
        raise Interrupted(_pending[0])


@contextlib.contextmanager
def interrupts_raised():
    """For the block, SIGINT and SIGTERM record the interrupt (:func:`pending_interrupt`) and
    raise :class:`Interrupted`; the previous handlers and no pending interrupt afterwards.

    A signal the process was started ignoring stays ignored (a background job of a script
    inherits SIGINT ignored, ``nohup`` SIGHUP): the user asked for that. Outside the main thread
    (where Python cannot set handlers) the block runs with the handlers it has.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _pending.clear()
    previous = {
        s: signal.signal(s, _record_and_raise) for s in INTERRUPT_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN
    }
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        _pending.clear()
