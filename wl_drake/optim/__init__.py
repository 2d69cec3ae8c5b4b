"""What the planner and NL-MPC share: Euler-defect constraints with analytic gradients, tuned solver options."""
