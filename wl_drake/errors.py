"""Errors that reach the user as one line on stderr, with the exit code they imply."""


class UserError(Exception):
    """Bad input from the user (a file, an argument): one-line message, exit code 2."""

    exit_code = 2


class PlanningError(Exception):
    """The planner found no plan from its initial guess: exit code 3."""

    exit_code = 3


class SimulationError(Exception):
    """The closed loop could not be simulated to the end (the plant's integrator gave up): exit code 5."""

    exit_code = 5
