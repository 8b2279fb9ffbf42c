"""The paper's experiments in simulation: protocols, a resumable parallel runner, the report."""

from baselines.experiments.protocol import PROTOCOLS, Protocol, RunSpec
from baselines.experiments.runner import execute_run, load_results, run_sweep

__all__ = ["PROTOCOLS", "Protocol", "RunSpec", "execute_run", "load_results", "run_sweep"]
