"""What one simulation is: its configuration (:mod:`~sbtwb_sim.sim.config`: the loop's settings
and the task's) and the scenario file that describes it (:mod:`~sbtwb_sim.sim.scenario`).

The loop that runs it is :mod:`sbtwb_sim.loop`; the MuJoCo models are :mod:`sbtwb_sim.physics`.
"""
