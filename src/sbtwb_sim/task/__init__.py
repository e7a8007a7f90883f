"""The task: what a run is asked to survive and how it is judged, apart from the physics.

The schedule of pushes, side wind and payloads (:mod:`~sbtwb_sim.task.schedule`), when a run
ends (:mod:`~sbtwb_sim.task.termination`), the outcome rules (:mod:`~sbtwb_sim.task.outcome`),
the verdict on a recorded run (:mod:`~sbtwb_sim.task.judge`) and the run's record
(:mod:`~sbtwb_sim.task.result`). Nothing here needs MuJoCo.
"""
