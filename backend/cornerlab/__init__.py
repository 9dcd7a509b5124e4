"""cornerlab: steady-state cornering solver and setup-tuning dashboard."""

__version__ = "0.1.0"
SOLVER_VERSION = __version__
