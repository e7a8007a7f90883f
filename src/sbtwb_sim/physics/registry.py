"""The model kind of a ``[simulation] model`` name."""

from __future__ import annotations

from .hinge import HingeModel
from .kind import MODEL_KIND_NAMES, ModelKind
from .steer_kind import SteerModel
from .wheels import WheelsModel

__all__ = ["MODEL_KINDS", "model_kind"]

MODEL_KINDS: dict[str, ModelKind] = {
    kind.name: kind
    for kind in (HingeModel(), WheelsModel(), SteerModel())
    if kind.name in MODEL_KIND_NAMES
}
"""The model kinds by name, in the order of :data:`~sbtwb_sim.physics.kind.MODEL_KIND_NAMES`."""


def model_kind(name: str) -> ModelKind:
    """The model kind of ``[simulation] model = name`` (KeyError for an unknown name)."""
    return MODEL_KINDS[name]
