"""The control loop, moved to :mod:`sbtwb_sim.loop`; this name is kept for existing imports."""

from ..loop import SimulationInterrupted, simulate, simulate_batch, voltage_bounds

__all__ = ["SimulationInterrupted", "simulate", "simulate_batch", "voltage_bounds"]
