"""dynfrac: 2D dynamic brittle fracture with the Lagrangian phase-field model."""
__version__ = "0.1.0"
