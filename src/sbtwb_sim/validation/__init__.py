"""Checks of the simulation against independent models: the linear loop, eq. (5)'s
linearisation, the hinge model against the wheels model, and ``sbtwb validate``'s report."""
