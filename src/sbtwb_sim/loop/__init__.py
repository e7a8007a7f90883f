"""The fixed-rate control loop: bicycles in MuJoCo under a discretised controller.

:func:`simulate` and :func:`simulate_batch` (:mod:`~sbtwb_sim.loop.api`) run the batched kernel
(:mod:`~sbtwb_sim.loop.kernel`), which composes the physics (:mod:`~sbtwb_sim.loop.bicycles`),
the controller and sensor banks (:mod:`~sbtwb_sim.loop.bank`), the drive
(:mod:`sbtwb_sim.physics.drive`), the task (:mod:`sbtwb_sim.task`) and an observer
(:mod:`~sbtwb_sim.loop.observer`); every read of the experiments' settings is in
:mod:`~sbtwb_sim.loop.plan`, every result is built in :mod:`~sbtwb_sim.loop.result`.
"""

from ..physics.drive import voltage_bounds
from .api import simulate, simulate_batch
from .kernel import SimulationInterrupted

__all__ = ["SimulationInterrupted", "simulate", "simulate_batch", "voltage_bounds"]
