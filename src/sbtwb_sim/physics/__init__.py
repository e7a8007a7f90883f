"""The MuJoCo side of the simulation: the bicycle's model kinds and how they are built.

- :mod:`~sbtwb_sim.physics.kind`: what the loop needs of a model kind (:class:`ModelKind`) and the
  kind names;
- :mod:`~sbtwb_sim.physics.registry`: the kind of a ``[simulation] model`` name;
- :mod:`~sbtwb_sim.physics.parts`: the pieces both kinds are built of (through ``mujoco.MjSpec``);
- :mod:`~sbtwb_sim.physics.hinge`: the bicycle hinged on its ground contact line (eq. (5));
- :mod:`~sbtwb_sim.physics.wheels`: the bicycle on two wheels on a floor;
- :mod:`~sbtwb_sim.physics.payload`: a load carried by the frame as one rigid body;
- :mod:`~sbtwb_sim.physics.drive`: the motor drive (supply, current limit, motor constants) and
  the voltage bounds the loop applies (no MuJoCo).

The wheels' and tyres' parameters (pure data, no MuJoCo) are
:mod:`~sbtwb_sim.wheel_parameters`, beside :class:`~sbtwb_sim.plant.BikeParameters`.
"""
