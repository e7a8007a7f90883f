"""The nonlinear simulation: MuJoCo model, discretised controllers, sensors, fixed-rate loop."""
