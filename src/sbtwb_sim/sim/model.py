"""Moved to :mod:`sbtwb_sim.physics` (hinge, parts, kind, loads, registry); these names re-export
it until the merge."""

from ..physics.hinge import (
    MODEL_PATH,
    SENSOR_NAMES,
    HingeModel,
    ModelIndex,
    batch_xml,
    linearize,
    load_model,
    load_model_file,
    mjcf_xml,
    motor_constant,
)
from ..physics.kind import strided
from ..physics.loads import frame_inertial
from ..physics.parts import GEOMETRY, SUPPLY_V, TIMESTEP_S, body_id
from ..physics.registry import MODEL_KINDS, model_kind

__all__ = [
    "GEOMETRY",
    "MODEL_KINDS",
    "MODEL_PATH",
    "SENSOR_NAMES",
    "SUPPLY_V",
    "TIMESTEP_S",
    "HingeModel",
    "ModelIndex",
    "batch_xml",
    "body_id",
    "frame_inertial",
    "linearize",
    "load_model",
    "load_model_file",
    "mjcf_xml",
    "model_kind",
    "motor_constant",
    "strided",
]
