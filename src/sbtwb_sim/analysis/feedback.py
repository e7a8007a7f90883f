"""The feedback loop in state space: ``u = R(s) (w - y)`` around the plant.

Nothing here goes through polynomials: the closed loop is assembled from the plant's and the
controller's realisations, so its eigenvalues are those of one well-scaled matrix.
"""

from __future__ import annotations

import control
import numpy as np

from ..errors import InputError

__all__ = ["check_loop", "closed_loop", "loop_transfer", "open_loop_matrix"]


def check_loop(plant: control.StateSpace, controller: control.StateSpace) -> None:
    """Raise :class:`InputError` unless plant and controller form a SISO continuous-time loop."""
    for what, sys in (("plant", plant), ("controller", controller)):
        if not isinstance(sys, control.StateSpace):
            raise InputError("must be a control.StateSpace", key=what, value=type(sys).__name__)
        if not sys.isctime():
            raise InputError("must be continuous-time", key=what, value=sys.dt)
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError(
                "must be SISO (one input, one output)",
                key=what,
                value=f"{sys.noutputs}x{sys.ninputs}",
            )
        for name in "ABCD":
            if not np.all(np.isfinite(np.asarray(getattr(sys, name), dtype=float))):
                raise InputError("has non-finite entries", key=f"{what}.{name}")


def _feedthrough_factor(plant: control.StateSpace, controller: control.StateSpace) -> float:
    """``1 / (1 + D_R D_P)``: the algebraic loop through both feed-throughs."""
    dd = 1.0 + float(controller.D[0, 0]) * float(plant.D[0, 0])
    if abs(dd) < 1e-12:
        raise InputError(
            "the loop is ill-posed: 1 + D_controller * D_plant = 0", key="controller.D", value=dd
        )
    return 1.0 / dd


def closed_loop(plant: control.StateSpace, controller: control.StateSpace) -> control.StateSpace:
    """The closed loop of negative feedback ``u = R(s) (w - y)``.

    Parameters
    ----------
    plant : control.StateSpace
        SISO plant, input U [V], output theta [rad] (e.g. :func:`sbtwb_sim.plant.linear_plant`).
    controller : control.StateSpace
        SISO controller R(s), input the error e = w - theta [rad], output U [V].

    Returns
    -------
    control.StateSpace
        Input ``w`` (the tilt reference [rad]), outputs ``[theta, U]`` ([rad], [V]); the state
        is ``[plant states; controller states]`` in that order, so an initial tilt is set on
        the plant's ``theta`` state and the controller starts at rest with zeros.
    """
    check_loop(plant, controller)
    Ap, Bp, Cp, Dp = (np.asarray(getattr(plant, k), dtype=float) for k in "ABCD")
    Ar, Br, Cr, Dr = (np.asarray(getattr(controller, k), dtype=float) for k in "ABCD")
    f = _feedthrough_factor(plant, controller)
    # u = f (C_r x_r - D_r C_p x_p + D_r w);  y = C_p x_p + D_p u
    u_x = f * np.hstack([-Dr @ Cp, Cr])
    u_w = f * Dr
    y_x = np.hstack([Cp, np.zeros_like(Cr)]) + Dp @ u_x
    y_w = Dp @ u_w
    n_p, n_r = Ap.shape[0], Ar.shape[0]
    A = np.block([[Ap, np.zeros((n_p, n_r))], [np.zeros((n_r, n_p)), Ar]])
    A = A + np.vstack([Bp @ u_x, -Br @ y_x])
    B = np.vstack([Bp @ u_w, Br - Br @ y_w])
    C = np.vstack([y_x, u_x])
    D = np.vstack([y_w, u_w])
    states = [f"plant.{s}" for s in plant.state_labels] + [
        f"controller.{s}" for s in controller.state_labels
    ]
    return control.ss(A, B, C, D, inputs=["w"], outputs=["theta", "U"], states=states)


def open_loop_matrix(plant: control.StateSpace, controller: control.StateSpace) -> np.ndarray:
    """``blockdiag(A_P, A_R)``: the state matrix of the loop when it is cut."""
    Ap = np.asarray(plant.A, dtype=float)
    Ar = np.asarray(controller.A, dtype=float)
    n_p, n_r = Ap.shape[0], Ar.shape[0]
    return np.block([[Ap, np.zeros((n_p, n_r))], [np.zeros((n_r, n_p)), Ar]])


def loop_transfer(plant: control.StateSpace, controller: control.StateSpace) -> control.StateSpace:
    """The loop transfer ``L(s) = R(s) P(s)`` (loop cut at the plant input), in state space.

    The state is ``[plant states; controller states]``; ``1 + L(s)`` has the closed-loop poles as
    zeros and the eigenvalues of :func:`open_loop_matrix` as poles.
    """
    check_loop(plant, controller)
    Ap, Bp, Cp, Dp = (np.asarray(getattr(plant, k), dtype=float) for k in "ABCD")
    Ar, Br, Cr, Dr = (np.asarray(getattr(controller, k), dtype=float) for k in "ABCD")
    n_p, n_r = Ap.shape[0], Ar.shape[0]
    A = np.block([[Ap, np.zeros((n_p, n_r))], [Br @ Cp, Ar]])
    B = np.vstack([Bp, Br @ Dp])
    C = np.hstack([Dr @ Cp, Cr])
    D = Dr @ Dp
    return control.ss(A, B, C, D, inputs=["U_in"], outputs=["U_out"])
