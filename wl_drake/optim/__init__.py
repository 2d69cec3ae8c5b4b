"""What the planner and NL-MPC share: Euler-defect and clearance constraints with analytic gradients, tuned solver options."""

from wl_drake.optim.autodiff import chain, values
from wl_drake.optim.clearance import ClearanceChunk, axle_clearances, axle_positions
from wl_drake.optim.defects import EulerDefects, augment, offset_jacobian
from wl_drake.optim.solvers import (
                                    TUNED_IPOPT,
                                    drake_warnings_silenced,
                                    ipopt_options,
                                    snopt_options,
                                    solve,
                                    solver_options,
                                    status_text,
)

__all__ = ["ClearanceChunk", "EulerDefects", "TUNED_IPOPT", "augment", "axle_clearances", "axle_positions", "chain", "drake_warnings_silenced", "ipopt_options",
           "offset_jacobian", "snopt_options", "solve", "solver_options", "status_text", "values"]
