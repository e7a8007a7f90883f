"""The nonlinear simulation: MuJoCo model, discretised controllers, sensors and the fixed-rate loop."""
