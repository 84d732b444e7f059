"""Experiments: runs and sweeps (``run``, ``sweep``), results files, statistics, claims, timing."""

from fest.experiments.runs import Job, run, run_one, sweep

__all__ = ["Job", "run", "run_one", "sweep"]
