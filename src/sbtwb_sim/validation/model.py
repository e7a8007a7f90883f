"""MuJoCo's linearisation about the upright next to eq. (5): the checks of ``validate-model``.

- :func:`compare_linearization`: the hinge model (``models/sbtwb.xml``): every entry of A and B
  within :data:`REL_TOL` of eq. (5), every zero entry of eq. (5) below :data:`ZERO_TOL` of the
  matrix's largest entry, and the committed file equal to ``mjcf_xml()`` of the parameters.
- :func:`compare_wheels_linearization`: the bicycle on its wheels
  (:func:`sbtwb_sim.validation.wheels_linear.wheels_comparison`), with the committed
  ``models/sbtwb_wheels.xml`` equal to ``wheels_mjcf_xml()``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..physics import hinge, wheels_build
from ..physics.drive import motor_constant
from ..plant import BikeParameters, bike_or_default, plant_matrices
from .wheels_linear import wheels_comparison

__all__ = [
    "GENERATED",
    "REL_TOL",
    "STATES",
    "ZERO_TOL",
    "compare_linearization",
    "compare_wheels_linearization",
]

REL_TOL = 0.01
"""Largest accepted relative error of a non-zero entry."""

ZERO_TOL = 1e-9
"""A zero entry of eq. (5) must stay below this fraction of the matrix's largest entry."""

STATES = ("theta", "theta_dot", "phi_dot")

GENERATED = "generated from the given parameters"
"""The default ``model`` label of a comparison on parameters other than Table I."""


def _entries(A_mj: np.ndarray, B_mj: np.ndarray, A5: np.ndarray, B5: np.ndarray) -> list[dict]:
    """Every entry of A and B: MuJoCo's, eq. (5)'s, the relative error and whether it passes."""
    entries: list[dict[str, Any]] = []
    for label, mj, ref in (("A", A_mj, A5), ("B", B_mj, B5)):
        scale = float(np.max(np.abs(ref)))
        for (i, j), r in np.ndenumerate(ref):
            m = float(mj[i, j])
            if r == 0.0:
                ok = abs(m) < ZERO_TOL * scale
                rel = None
            else:
                rel = abs(m - r) / abs(r)
                ok = rel <= REL_TOL
            entries.append(
                {
                    "matrix": label,
                    "row": STATES[i],
                    "col": STATES[j] if label == "A" else "U",
                    "mujoco": m,
                    "eq5": float(r),
                    "rel_error": rel,
                    "zero": r == 0.0,
                    "ok": bool(ok),
                }
            )
    return entries


def compare_linearization(
    params: BikeParameters | None = None, *, generated_label: str = GENERATED
) -> dict[str, Any]:
    """The hinge model's linearisation against eq. (5), as a JSON-ready mapping.

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I, read from the committed ``models/sbtwb.xml``; other parameters
        are compared on the model generated from them.
    generated_label : str
        The ``model`` entry when ``params`` is given.

    Returns
    -------
    dict
        ``{"ok", "model_file_current", "rel_tol", "zero_tol", "max_rel_error", "model",
        "entries": [{"matrix", "row", "col", "mujoco", "eq5", "rel_error", "zero", "ok"}],
        "notes"}``. ``ok`` also needs ``models/sbtwb.xml`` to equal ``mjcf_xml()`` (default
        parameters only).

    Raises
    ------
    InputError
        ``"missing"`` (file: ``models/sbtwb.xml``) when the committed model is absent.
    """
    p = bike_or_default(params)
    if params is None and not hinge.MODEL_PATH.is_file():
        raise InputError("missing", file=str(hinge.MODEL_PATH))
    mj_model = (
        hinge.load_model_file(hinge.MODEL_PATH, supply_v=None)
        if params is None
        else hinge.load_model(p, supply_v=None)
    )
    A_mj, B_mj = hinge.linearize(mj_model)
    A5, B5, _, _ = plant_matrices(p)
    entries = _entries(A_mj, B_mj, A5, B5)
    rels = [e["rel_error"] for e in entries if e["rel_error"] is not None]
    current = params is not None or hinge.MODEL_PATH.read_text(encoding="utf-8") == hinge.mjcf_xml()
    notes = [
        "MuJoCo's dcmotor uses one constant K = sqrt(Km Ke) for torque and back-EMF; "
        f"K = {motor_constant(p):.6g} (Km = {p.Km:g}, Ke = {p.Ke:g})",
        "no inductance: the current is algebraic, as in eq. (5)",
        "row theta is d theta/dt = theta_dot by the choice of states; the other rows are "
        "central differences of MuJoCo's qacc (mj_forward)",
    ]
    return {
        "ok": all(e["ok"] for e in entries) and current,
        "model_file_current": current,
        "rel_tol": REL_TOL,
        "zero_tol": ZERO_TOL,
        "max_rel_error": max(rels) if rels else 0.0,
        "model": str(hinge.MODEL_PATH) if params is None else generated_label,
        "entries": entries,
        "notes": notes,
    }


def compare_wheels_linearization(
    params: BikeParameters | None = None, *, generated_label: str = GENERATED
) -> dict[str, Any]:
    """The wheels model's comparison (:func:`sbtwb_sim.validation.wheels_linear.wheels_comparison`).

    ``ok`` also needs ``models/sbtwb_wheels.xml`` to equal ``wheels_mjcf_xml()`` (default
    parameters only); ``generated_label`` is the ``model`` entry when ``params`` is given.
    """
    result = wheels_comparison(params)
    current = (
        params is not None
        or wheels_build.WHEELS_MODEL_PATH.read_text(encoding="utf-8")
        == wheels_build.wheels_mjcf_xml()
    )
    result["model_file_current"] = current
    result["ok"] = bool(result["ok"]) and current
    result["model"] = str(wheels_build.WHEELS_MODEL_PATH) if params is None else generated_label
    return result
