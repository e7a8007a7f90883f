"""The feedback loop in state space: the controller fed by the plant's measured signals.

A controller's inputs name what it measures (:data:`SIGNAL_NAMES`): the tilt error
``w - theta`` of the paper's controllers, or the tilt, the gyro's tilt rate and the encoder's
flywheel speed of a multi-measurement controller. Either way the loop has one cut that opens
every path, the plant input: :func:`loop_transfer` is ``L(s)`` there, the SISO transfer from a
voltage injected at the plant input to the voltage the controller answers with (sign for
negative feedback), and :func:`closed_loop` is the loop closed, with the tilt reference ``w``.

Nothing here goes through polynomials: the closed loop is assembled from the plant's and the
controller's realisations, so its eigenvalues are those of one well-scaled matrix.
"""

from __future__ import annotations

import control
import numpy as np

from ..errors import InputError

__all__ = [
    "SIGNAL_NAMES",
    "check_loop",
    "closed_loop",
    "controller_inputs",
    "loop_transfer",
    "measurement",
    "open_loop_matrix",
]

SIGNAL_NAMES: tuple[str, ...] = ("tilt_error", "tilt", "tilt_rate", "wheel_speed")
"""What a controller input may measure: ``tilt_error`` = w - theta [rad], ``tilt`` = theta
[rad], ``tilt_rate`` = theta_dot [rad/s], ``wheel_speed`` = phi_dot [rad/s] (ideal sensors)."""

_TILT_SIGN = {"tilt_error": -1.0, "tilt": 1.0}
_STATE_OF = {"tilt_rate": "theta_dot", "wheel_speed": "phi_dot"}


def controller_inputs(controller: control.StateSpace) -> tuple[str, ...]:
    """What each controller input measures: its ``input_labels``, one unnamed input the tilt error.

    Raises
    ------
    InputError
        An input label that names no measured signal.
    """
    labels = tuple(str(s) for s in controller.input_labels)
    if len(labels) == 1 and labels[0] not in SIGNAL_NAMES:
        return ("tilt_error",)
    unknown = [s for s in labels if s not in SIGNAL_NAMES]
    if unknown:
        raise InputError(
            f"unknown controller input (known: {', '.join(SIGNAL_NAMES)})",
            key="controller.inputs",
            value=unknown[0],
        )
    return labels


def _row(plant: control.StateSpace, name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """``(c, d, e)`` of one measured signal ``y = c x + d u + e w`` of the plant."""
    Cp = np.asarray(plant.C, dtype=float)[0]
    Dp = np.asarray(plant.D, dtype=float)[0]
    if name in _TILT_SIGN:
        sign = _TILT_SIGN[name]
        return sign * Cp, sign * Dp, -sign
    labels = [str(s) for s in plant.state_labels]
    state = _STATE_OF[name]
    if state not in labels:
        raise InputError(
            f"the plant has no state {state!r} (its states: {', '.join(labels)}) for the "
            "controller input",
            key="controller.inputs",
            value=name,
        )
    c = np.zeros(plant.nstates)
    c[labels.index(state)] = 1.0
    return c, np.zeros(Dp.shape), 0.0


def measurement(
    plant: control.StateSpace, controller: control.StateSpace
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The controller's inputs as signals of the plant: ``y_m = C_m x_p + D_m u + E_m w``.

    Parameters
    ----------
    plant : control.StateSpace
        SISO plant, input U [V], output theta [rad]; ``tilt_rate`` and ``wheel_speed`` need
        states labelled ``theta_dot`` and ``phi_dot`` (as :func:`sbtwb_sim.plant.linear_plant`'s).
    controller : control.StateSpace
        Its inputs named by :func:`controller_inputs`.

    Returns
    -------
    C_m, D_m, E_m : ndarray
        Shapes ``(m, n_p)``, ``(m, 1)``, ``(m, 1)`` for ``m`` controller inputs; ``w`` is the tilt
        reference [rad] (the tilt error is ``w - theta``, the measured tilt ``theta - w``).
    """
    rows = [_row(plant, name) for name in controller_inputs(controller)]
    Cm = np.array([c for c, _, _ in rows], dtype=float).reshape(len(rows), plant.nstates)
    Dm = np.array([d for _, d, _ in rows], dtype=float).reshape(len(rows), 1)
    Em = np.array([[e] for _, _, e in rows], dtype=float)
    return Cm, Dm, Em


def check_loop(plant: control.StateSpace, controller: control.StateSpace) -> None:
    """Raise :class:`InputError` unless plant and controller form a continuous-time loop.

    The plant is SISO (voltage in, tilt out); the controller has one output (the voltage) and
    inputs that name measured signals (:func:`controller_inputs`).
    """
    for what, sys in (("plant", plant), ("controller", controller)):
        if not isinstance(sys, control.StateSpace):
            raise InputError("must be a control.StateSpace", key=what, value=type(sys).__name__)
        if not sys.isctime():
            raise InputError("must be continuous-time", key=what, value=sys.dt)
        for name in "ABCD":
            if not np.all(np.isfinite(np.asarray(getattr(sys, name), dtype=float))):
                raise InputError("has non-finite entries", key=f"{what}.{name}")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise InputError(
            "must be SISO (one input, one output)",
            key="plant",
            value=f"{plant.noutputs}x{plant.ninputs}",
        )
    if controller.noutputs != 1:
        raise InputError(
            "must have one output (the voltage)",
            key="controller",
            value=f"{controller.noutputs}x{controller.ninputs}",
        )
    controller_inputs(controller)


def _feedthrough_factor(Dr: np.ndarray, Dm: np.ndarray) -> float:
    """``1 / (1 - D_R D_m)``: the algebraic loop through both feed-throughs."""
    dd = 1.0 - float((Dr @ Dm)[0, 0])
    if abs(dd) < 1e-12:
        raise InputError(
            "the loop is ill-posed: 1 - D_controller * D_measured = 0", key="controller.D", value=dd
        )
    return 1.0 / dd


def closed_loop(plant: control.StateSpace, controller: control.StateSpace) -> control.StateSpace:
    """The closed loop ``u = R(s) y_m`` (for the tilt error, ``u = R(s) (w - theta)``).

    Parameters
    ----------
    plant : control.StateSpace
        SISO plant, input U [V], output theta [rad] (e.g. :func:`sbtwb_sim.plant.linear_plant`).
    controller : control.StateSpace
        Controller R(s), inputs the measured signals ``y_m`` (:func:`measurement`; a single
        unnamed input is the tilt error e = w - theta [rad]), output U [V].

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
    Cm, Dm, Em = measurement(plant, controller)
    f = _feedthrough_factor(Dr, Dm)
    n_p, n_r = Ap.shape[0], Ar.shape[0]
    # u = f (C_r x_r + D_r C_m x_p + D_r E_m w);  y_m = C_m x_p + D_m u + E_m w
    u_x = f * np.hstack([Dr @ Cm, Cr])
    u_w = f * (Dr @ Em)
    m_x = np.hstack([Cm, np.zeros((Cm.shape[0], n_r))]) + Dm @ u_x
    m_w = Em + Dm @ u_w
    y_x = np.hstack([Cp, np.zeros((1, n_r))]) + Dp @ u_x
    y_w = Dp @ u_w
    A = np.block([[Ap, np.zeros((n_p, n_r))], [np.zeros((n_r, n_p)), Ar]])
    A = A + np.vstack([Bp @ u_x, Br @ m_x])
    B = np.vstack([Bp @ u_w, Br @ m_w])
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
    """The loop transfer ``L(s) = -R(s) M(s)``, cut at the plant input, in state space.

    ``M(s)`` is the plant from its input to the controller's measured signals (without ``w``):
    for a tilt-error controller ``L = R P``. The state is ``[plant states; controller
    states]``; ``1 + L(s)`` has the closed-loop poles as zeros and the eigenvalues of
    :func:`open_loop_matrix` as poles.
    """
    check_loop(plant, controller)
    Ap, Bp = (np.asarray(getattr(plant, k), dtype=float) for k in "AB")
    Ar, Br, Cr, Dr = (np.asarray(getattr(controller, k), dtype=float) for k in "ABCD")
    Cm, Dm, _ = measurement(plant, controller)
    # the controller's state is kept with the sign of R fed by -M (for the tilt error, by P)
    Cn, Dn = -Cm, -Dm
    n_p, n_r = Ap.shape[0], Ar.shape[0]
    A = np.block([[Ap, np.zeros((n_p, n_r))], [Br @ Cn, Ar]])
    B = np.vstack([Bp, Br @ Dn])
    C = np.hstack([Dr @ Cn, Cr])
    D = Dr @ Dn
    return control.ss(A, B, C, D, inputs=["U_in"], outputs=["U_out"])
