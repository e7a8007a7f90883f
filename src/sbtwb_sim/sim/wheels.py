"""Moved to :mod:`sbtwb_sim.physics` (wheels, wheels_build, wheels_pose, tyres); these names
re-export it until the merge."""

from ..physics.tyres import spheroid_crown_radius, tyre_semi_axes, tyre_track
from ..physics.wheel_parameters import WheelParameters
from ..physics.wheels import WheelsModel
from ..physics.wheels_build import (
    WHEELS_MODEL_PATH,
    WHEELS_SENSOR_NAMES,
    WheelsIndex,
    frame_mass_properties,
    load_wheels_model,
    load_wheels_model_file,
    wheels_mjcf_xml,
)
from ..physics.wheels_pose import place_upright, rest_sink, roll_state, roll_states

__all__ = [
    "WHEELS_MODEL_PATH",
    "WHEELS_SENSOR_NAMES",
    "WheelParameters",
    "WheelsIndex",
    "WheelsModel",
    "frame_mass_properties",
    "load_wheels_model",
    "load_wheels_model_file",
    "place_upright",
    "rest_sink",
    "roll_state",
    "roll_states",
    "spheroid_crown_radius",
    "tyre_semi_axes",
    "tyre_track",
    "wheels_mjcf_xml",
]
