"""Moved to :mod:`sbtwb_sim.physics.wheels`; these names re-export it until the merge."""

from ..physics.wheels import (
    WHEELS_MODEL_PATH,
    WHEELS_SENSOR_NAMES,
    WheelParameters,
    WheelsIndex,
    WheelsModel,
    frame_mass_properties,
    load_wheels_model,
    load_wheels_model_file,
    place_upright,
    rest_sink,
    roll_state,
    roll_states,
    spheroid_crown_radius,
    tyre_semi_axes,
    tyre_track,
    wheels_mjcf_xml,
)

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
