"""The wheels model linearised about the upright, and the closed-form effects that explain it.

:func:`linearize_wheels` linearises ``models/sbtwb_wheels.xml`` with MuJoCo's
``mjd_transitionFD`` and reduces it to the roll dynamics in eq. (5)'s states ``[theta, theta_dot,
phi_dot]``:

1. the bicycle is put upright at rest on its tyres
   (:func:`~sbtwb_sim.physics.wheels_pose.place_upright`),
   the integrator switched to Euler (``mjd_transitionFD`` does not support RK4) with a tiny step
   ``dt``; the discrete transition ``[x; u] -> [x+; u]`` is converted to continuous time with the
   matrix logarithm (exact for the zero-order-held input);
2. the states kept are the antisymmetric ones (lateral, roll, yaw, flywheel: the bicycle is
   symmetric about its x-z plane, and a test checks that they decouple from the rest to 1e-6),
   without the cyclic positions (lateral position, yaw angle, flywheel angle: nothing depends on
   them), i.e. ``[roll, roll rate, lateral velocity, yaw rate, flywheel rate]``;
3. the three slowest modes are kept (the two others are the tyres' lateral and yaw slip, decaying at
   about ``2 / timeconst``) by spectral projection, in the coordinates theta (= -roll, the hinge's
   axis is -x), theta_dot, phi_dot;
4. the Euler step's O(dt) error is removed by Richardson extrapolation (``2 L(dt) - L(2 dt)``).

:func:`predicted_roll_matrices` is the independent prediction: eq. (5) re-derived from the Lagrange
equations of the frame, flywheel and a lateral contact coordinate, with the named effects:

- **crown radius** rho: the tyre rolls on its crown, so the gravity moment about the contact is
  ``(B_ - M rho) g theta`` instead of ``B_ g theta`` (M = m1 + m2): the gravity entries scale by
  ``(B_ - M rho) / B_``;
- **contact compliance, sink**: the tyres sink ``delta = g (1 - d) timeconst^2 dampratio^2`` into
  the floor (MuJoCo's rest penetration, "solref" documentation) and the bicycle rolls about the
  contact point at ``-delta / 2``: every height above the roll axis shrinks by ``delta / 2``;
- **contact compliance, soft friction**: MuJoCo's friction does not hold the tyre exactly: the
  lateral slip acceleration is ``(1 - kappa) a_free - kappa b s`` with ``b = 2 / (d timeconst)``
  and ``kappa = 2 A / (2 A + R)`` (A the lateral inverse inertia of the contact point, R MuJoCo's
  regulariser of the friction rows, ``mjData.efc_R``; two tyres share the load). A little slip
  gives a small roll-rate term (eq. (5) has none) and a small input entry in the theta row;
- **wheel inertia**: none at rest: the wheels' mass and roll inertia are part of Table I's m1 and
  I1 (the generator takes them out of the frame), and their spin axis is perpendicular to the roll
  axis. A test checks that other wheel masses leave the linearisation unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
import scipy.linalg

from ..physics.wheels_build import WheelsIndex, load_wheels_model
from ..physics.wheels_pose import place_upright
from ..plant import BikeParameters, bike_or_default, plant_matrices
from ..wheel_parameters import WheelParameters

__all__ = [
    "EFFECTS",
    "LINEARIZATION_DT_S",
    "WheelsLinearization",
    "crown_factor",
    "linearize_wheels",
    "predicted_roll_matrices",
    "rest_sink_m",
]

LINEARIZATION_DT_S = 1e-6
"""Euler step of the finite-difference transition [s] (and twice it for the extrapolation)."""

EFFECTS = ("crown radius", "contact compliance: sink", "contact compliance: soft friction")
"""The named effects of :func:`predicted_roll_matrices`, in the order they are switched on."""


@dataclass(frozen=True)
class WheelsLinearization:
    """MuJoCo's linearisation of the wheels model reduced to the roll dynamics.

    Attributes
    ----------
    A : ndarray, shape (3, 3)
        ``d/dt [theta, theta_dot, phi_dot] = A x + B U`` [1/s^2, 1/s, ...].
    B : ndarray, shape (3, 1)
        [rad/s^2 per V].
    eigenvalues : ndarray
        All eigenvalues of the kept antisymmetric states [1/s] (the three slow ones first).
    decoupling : float
        Largest coupling from the other states into the kept ones (0 by symmetry).
    sink_m : float
        Rest penetration of the tyres into the floor, as the settled model has it [m].
    friction_regularizer : float
        MuJoCo's ``efc_R`` of a tyre's lateral friction row at rest.
    """

    A: np.ndarray
    B: np.ndarray
    eigenvalues: np.ndarray
    decoupling: float
    sink_m: float
    friction_regularizer: float


def _continuous(model: mujoco.MjModel, data: mujoco.MjData, dt: float) -> tuple[np.ndarray, ...]:
    """(Ac, Bc) of the motor input by ``mjd_transitionFD`` at step ``dt`` and the matrix log."""
    saved = (model.opt.integrator, model.opt.timestep, model.opt.tolerance, model.opt.iterations)
    try:
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        model.opt.timestep = dt
        model.opt.tolerance = 0.0  # a fixed number of solver iterations: smooth differences
        model.opt.iterations = 200
        mujoco.mj_forward(model, data)
        n = 2 * model.nv
        A = np.zeros((n, n))
        B = np.zeros((n, model.nu))
        mujoco.mjd_transitionFD(model, data, 1e-7, True, A, B, None, None)
    finally:
        model.opt.integrator, model.opt.timestep = saved[0], saved[1]
        model.opt.tolerance, model.opt.iterations = saved[2], saved[3]
    motor = int(model.actuator("motor").id)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B[:, motor]
    aug[n, n] = 1.0
    log = scipy.linalg.logm(aug)
    log = np.real(log) / dt
    return log[:n, :n], log[:n, n : n + 1]


def _slow_roll(
    A: np.ndarray, B: np.ndarray, keep: list[int], coords: list[int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spectral projection of (A, B) restricted to ``keep`` onto its three slowest modes.

    Returns the reduced (A, B) in the coordinates ``coords`` (indices into ``keep``) and all the
    eigenvalues of the restricted matrix, the three slow ones first.
    """
    S = A[np.ix_(keep, keep)]
    lam, V = np.linalg.eig(S)
    order = np.argsort(np.abs(lam))
    slow = order[:3]
    W = np.linalg.inv(V)[slow, :]
    T = V[np.ix_(coords, slow)]
    Ar = np.real(T @ np.diag(lam[slow]) @ np.linalg.inv(T))
    Br = np.real(T @ W @ B[keep])
    return Ar, Br, lam[order]


def linearize_wheels(
    model: mujoco.MjModel, *, dt: float = LINEARIZATION_DT_S
) -> WheelsLinearization:
    """Linearise the wheels model about the upright and reduce it to eq. (5)'s roll states.

    Parameters
    ----------
    model : mujoco.MjModel
        From :func:`~sbtwb_sim.physics.wheels_build.load_wheels_model` (the ctrlrange does not
        matter).
    dt : float
        Euler step of the finite-difference transition [s]; the result is extrapolated from ``dt``
        and ``2 dt``.

    Returns
    -------
    WheelsLinearization
    """
    idx = WheelsIndex(model)
    data = mujoco.MjData(model)
    sink = place_upright(model, data, 0.0, index=idx)
    friction_r = _lateral_friction_regularizer(model, data)
    nv = model.nv
    r = idx.root_dof
    keep = [r + 3, nv + r + 3, nv + r + 1, nv + r + 5, nv + idx.wheel_dof]
    others = [i for i in range(2 * nv) if i not in keep]
    results = []
    decoupling = 0.0
    for step in (dt, 2 * dt):
        Ac, Bc = _continuous(model, data, step)
        decoupling = max(decoupling, float(np.max(np.abs(Ac[np.ix_(keep, others)]))))
        results.append(_slow_roll(Ac, Bc, keep, [0, 1, 4]))
    (A1, B1, lam), (A2, B2, _) = results
    A = 2 * A1 - A2
    B = 2 * B1 - B2
    flip = np.diag([-1.0, -1.0, 1.0])  # theta = -roll (the hinge model's axis is -x)
    return WheelsLinearization(flip @ A @ flip, flip @ B, lam, decoupling, sink, friction_r)


def _lateral_friction_regularizer(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """MuJoCo's regulariser R of the first tyre contact's lateral (world y) friction row."""
    for i in range(data.ncon):
        con = data.contact[i]
        frame = np.asarray(con.frame).reshape(3, 3)  # rows: normal, tangent 1, tangent 2
        lateral = int(np.argmax(np.abs(frame[1:, 1]))) + 1
        return float(data.efc_R[con.efc_address + lateral])
    raise RuntimeError("the upright bicycle has no tyre contact")


def rest_sink_m(params: BikeParameters, wheels: WheelParameters) -> float:
    """The tyres' rest penetration predicted by MuJoCo's documented formula [m].

    ``r = g (1 - d) timeconst^2 dampratio^2`` for a constant impedance d (``solimp`` d0 = d_width),
    a contact whose unconstrained acceleration is gravity ("solref" in MuJoCo's modelling guide).
    """
    w = wheels
    return params.g * (1 - w.contact_impedance) * (w.contact_timeconst_s * w.contact_dampratio) ** 2


def predicted_roll_matrices(
    params: BikeParameters | None = None,
    wheels: WheelParameters | None = None,
    *,
    crown: bool = True,
    sink_m: float | None = 0.0,
    friction_regularizer: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (5) with the named effects, from the Lagrange equations (independent of MuJoCo's solver).

    Coordinates: the lateral position y of the frame's contact point, theta, phi. With ``m_i`` at
    heights ``h_i - delta/2`` above the roll axis, the kinetic energy is ``sum m_i (y' +
    (h_i - delta/2) theta')^2 / 2 + I1 theta'^2 / 2 + I2 (theta' + phi')^2 / 2``, the gravity moment
    ``(B_ - M rho) g theta``, the motor torque ``a Km (U - a Ke phi') / R`` on phi, and the
    lateral contact force ``f`` holds the slip ``s = y'`` by MuJoCo's law
    ``y'' = (1 - kappa) a_free - kappa b s``. The 4-state model is reduced to its three slow modes
    as the MuJoCo linearisation is.

    Parameters
    ----------
    params, wheels : optional
        The bicycle and its wheels (Table I and the documented defaults).
    crown : bool
        Include the crown radius effect.
    sink_m : float or None
        Tyre sink delta [m]; None: :func:`rest_sink_m`.
    friction_regularizer : float or None
        MuJoCo's R of a lateral friction row; None: rigid friction (no slip, kappa = 1).

    Returns
    -------
    A : ndarray, shape (3, 3)
    B : ndarray, shape (3, 1)
    """
    p = bike_or_default(params)
    w = wheels or WheelParameters()
    delta = rest_sink_m(p, w) if sink_m is None else float(sink_m)
    M = p.m1 + p.m2
    h1, h2 = p.h1 - delta / 2, p.h2 - delta / 2
    Bm = p.m1 * h1 + p.m2 * h2
    Am = p.m1 * h1**2 + p.m2 * h2**2 + p.I1 + p.I2
    rho = w.crown_radius_m if crown else 0.0
    if friction_regularizer is None:
        # Rigid contact: y'' = 0, the plant is eq. (5) with the modified constants.
        q = BikeParameters(**{**p.to_dict(), "h1": h1, "h2": h2})
        A, B, _, _ = plant_matrices(q)
        A = A.copy()
        A[1:, 0] *= (Bm - M * rho) / Bm
        return A, B
    mass = np.array([[M, Bm, 0.0], [Bm, Am, p.I2], [0.0, p.I2, p.I2]])
    inv = np.linalg.inv(mass)
    stiff = (Bm - M * rho) * p.g
    emf = p.a**2 * p.Km * p.Ke / p.R
    drive = p.a * p.Km / p.R
    # states [theta, y', theta', phi']; generalised forces Q = G x + H U
    G = np.zeros((3, 4))
    G[1, 0] = stiff
    G[2, 3] = -emf
    H = np.array([[0.0], [0.0], [drive]])
    a_ii = inv[0, 0]
    kappa = 2 * a_ii / (2 * a_ii + friction_regularizer)
    b = 2.0 / (w.contact_impedance * w.contact_timeconst_s)
    slip = np.array([0.0, 1.0, 0.0, 0.0])
    force = -(kappa / a_ii) * (inv[0] @ G + b * slip)
    force_u = -(kappa / a_ii) * (inv[0] @ H)
    e0 = np.array([1.0, 0.0, 0.0])
    full_a = np.zeros((4, 4))
    full_a[0, 2] = 1.0
    full_a[1:] = inv @ (G + np.outer(e0, force))
    full_b = np.zeros((4, 1))
    full_b[1:] = inv @ (H + np.outer(e0, force_u))
    Ar, Br, _ = _slow_roll(full_a, full_b, [0, 1, 2, 3], [0, 2, 3])
    return Ar, Br


def crown_factor(params: BikeParameters, wheels: WheelParameters) -> float:
    """The closed-form crown effect ``(B_ - M rho) / B_`` on the gravity entries [-]."""
    M = params.m1 + params.m2
    return (params.gravity_moment - M * wheels.crown_radius_m) / params.gravity_moment


EXPLAIN_REL = 0.01
"""The named effects must predict every entry's difference from eq. (5) to this fraction of it..."""

EXPLAIN_ABS = 1e-5
"""...or to this fraction of the matrix's largest entry (for differences that small)."""

WHEEL_INERTIA_TOL = 1e-5
"""Doubling the wheels' mass and inertia may change no entry by more than this fraction of the
matrix's largest entry (the predicted wheel-inertia effect at rest is zero; MuJoCo's contact
regulariser depends a little on the bodies' weights)."""

STATES = ("theta", "theta_dot", "phi_dot")


def _heavy_linearization(p: BikeParameters, w: WheelParameters) -> WheelsLinearization | None:
    """The linearisation with the wheels' mass and inertia doubled (None when they do not fit)."""
    heavy = replace(
        w,
        wheel_mass_kg=2 * w.wheel_mass_kg,
        wheel_spin_inertia_kg_m2=2 * w.wheel_spin_inertia_kg_m2,
        wheel_diametral_inertia_kg_m2=2 * w.wheel_diametral_inertia_kg_m2,
    )
    try:
        return linearize_wheels(load_wheels_model(p, heavy, supply_v=None))
    except Exception:  # the doubled wheels do not fit in m1/I1: no check
        return None


def _explained_entries(
    lin: WheelsLinearization,
    lin_heavy: WheelsLinearization | None,
    steps: list[tuple[np.ndarray, np.ndarray]],
) -> tuple[list[dict[str, object]], float]:
    """Every entry beside eq. (5) with each effect's contribution, and the wheel-inertia change.

    ``steps`` are eq. (5) and the predictions with the :data:`EFFECTS` switched on one after the
    other; the change is the largest entry difference with doubled wheels, in units of the
    matrix scale (0 without ``lin_heavy``).
    """
    (A5, B5), (Ap, Bp) = steps[0], steps[-1]
    entries: list[dict[str, object]] = []
    change = 0.0
    for label, mj, ref, pred, k in (("A", lin.A, A5, Ap, 0), ("B", lin.B, B5, Bp, 1)):
        scale = float(np.max(np.abs(ref)))
        if lin_heavy is not None:
            other = lin_heavy.A if label == "A" else lin_heavy.B
            change = max(change, float(np.max(np.abs(other - mj))) / scale)
        for (i, j), r in np.ndenumerate(ref):
            m = float(mj[i, j])
            diff = m - float(r)
            rest = m - float(pred[i, j])
            contributions = {
                name: float(steps[s + 1][k][i, j] - steps[s][k][i, j])
                for s, name in enumerate(EFFECTS)
            }
            ok = abs(rest) <= max(EXPLAIN_REL * abs(diff), EXPLAIN_ABS * scale)
            entries.append(
                {
                    "matrix": label,
                    "row": STATES[i],
                    "col": STATES[j] if label == "A" else "U",
                    "eq5": float(r),
                    "mujoco": m,
                    "difference": diff,
                    "effects": contributions,
                    "predicted": float(pred[i, j]),
                    "unexplained": rest,
                    "ok": bool(ok),
                }
            )
    return entries, change


def wheels_comparison(
    params: BikeParameters | None = None, wheels: WheelParameters | None = None
) -> dict[str, object]:
    """MuJoCo's roll linearisation of the wheels model beside eq. (5), each difference explained.

    Every entry gets the eq. (5) value, MuJoCo's, their difference, the closed-form contribution of
    each named effect (:data:`EFFECTS`, switched on one after the other in
    :func:`predicted_roll_matrices`), the predicted value with all of them and the unexplained
    rest. An entry is explained when the rest is within :data:`EXPLAIN_REL` of the difference or
    :data:`EXPLAIN_ABS` of the matrix's largest entry. The wheel-inertia effect (predicted zero at
    rest) is checked by linearising again with the wheels' mass and inertia doubled.

    Returns
    -------
    dict
        ``{"ok", "entries": [...], "effects": {...}, "eigenvalues", "decoupling", "sink_m",
        "sink_predicted_m", "wheel_inertia_change", "crown_factor", "notes"}``.
    """
    p = bike_or_default(params)
    w = wheels or WheelParameters()
    lin = linearize_wheels(load_wheels_model(p, w, supply_v=None))
    lin_heavy = _heavy_linearization(p, w)
    A5, B5, _, _ = plant_matrices(p)
    sink = rest_sink_m(p, w)
    steps = [
        (A5, B5),
        predicted_roll_matrices(p, w, crown=True, sink_m=0.0),
        predicted_roll_matrices(p, w, crown=True, sink_m=sink),
        predicted_roll_matrices(
            p, w, crown=True, sink_m=sink, friction_regularizer=lin.friction_regularizer
        ),
    ]
    entries, change = _explained_entries(lin, lin_heavy, steps)
    scale_a = float(np.max(np.abs(A5)))
    decoupled = lin.decoupling <= 1e-6 * scale_a
    inertia_ok = lin_heavy is None or change <= WHEEL_INERTIA_TOL
    return {
        "ok": all(e["ok"] for e in entries) and decoupled and inertia_ok,
        "entries": entries,
        "explain_rel": EXPLAIN_REL,
        "explain_abs": EXPLAIN_ABS,
        "crown_factor": crown_factor(p, w),
        "sink_m": lin.sink_m,
        "sink_predicted_m": sink,
        "friction_regularizer": lin.friction_regularizer,
        "eigenvalues": [complex(v) for v in lin.eigenvalues],
        "eigenvalues_eq5": [complex(v) for v in np.linalg.eigvals(A5)],
        "decoupling": lin.decoupling,
        "wheel_inertia_change": change if lin_heavy is not None else None,
        "wheel_inertia_tol": WHEEL_INERTIA_TOL,
        "wheels": w.to_dict(),
    }
