"""Planning and LPV-MPC tracking of an autonomous articulated wheel loader's loading cycle, on Drake."""

__version__ = "0.1.0"
