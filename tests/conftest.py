"""Shared pytest fixtures for the wl_drake tests (the package is installed by .ci/run)."""
