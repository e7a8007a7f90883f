"""The MuJoCo side of the simulation: the model kinds and the motor drive."""
