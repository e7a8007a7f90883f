"""The bicycle's physical parameters (Table I) and its linear plant (eq. 5, 6).

States ``x = [theta, theta_dot, phi_dot]``: theta [rad] is the frame's tilt from the vertical,
phi [rad] the flywheel's rotation relative to the frame (the motor shaft, before the gear). Input
``U`` [V] is the motor terminal voltage, output ``theta`` [rad].

Derivation (the paper's eq. 2-4, with ``A_ = m1 h1^2 + m2 h2^2 + I1 + I2`` and
``B_ = m1 h1 + m2 h2``)::

    A_ theta_ddot + I2 phi_ddot - B_ g theta = 0          (frame, linearised)
    I2 (theta_ddot + phi_ddot) = tau                      (flywheel)
    tau = a Km (U - a Ke phi_dot) / R                     (DC motor through gear a:1)

so ``(A_ - I2) theta_ddot = B_ g theta - tau``. The paper prints ``a`` instead of ``a**2`` in the
back-EMF entries; this module uses the physically right ``a**2`` (identical for the paper's a = 1).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import control
import numpy as np
import tomli_w

from .errors import InputError
from .fileio import read_toml, write_atomic
from .schema import check_keys, in_file
from .settings import check_current_limit

__all__ = [
    "BIKE_KEYS",
    "FRICTION_KEYS",
    "PARAMETER_KEYS",
    "BikeParameters",
    "bike_or_default",
    "linear_plant",
    "load_parameters",
    "read_bike",
    "read_parameter_file",
    "save_parameters",
]


FRICTION_KEYS: tuple[str, ...] = ("b_v", "tau_c")
"""The flywheel joint's friction parameters (zero allowed, zero by default)."""


@dataclass(frozen=True)
class BikeParameters:
    """Physical parameters of the bicycle, Table I of the paper by default.

    Attributes
    ----------
    I1 : float
        Moment of inertia of the bicycle (frame and motor, flywheel excluded) about its centre of
        mass, about the tilt axis [kg m^2].
    h1 : float
        Height of the bicycle's centre of mass above the ground contact line [m].
    I2 : float
        Moment of inertia of the flywheel about its own axis [kg m^2].
    h2 : float
        Height of the flywheel's axis (its centre of mass) above the ground contact line [m].
    m1 : float
        Mass of the bicycle including the DC motor, flywheel excluded [kg].
    m2 : float
        Mass of the flywheel [kg].
    Ke : float
        Back-EMF constant of the motor [V s/rad].
    Km : float
        Torque constant of the motor [N m/A].
    R : float
        Armature resistance of the motor [ohm].
    a : float
        Gear ratio a:1 between motor and flywheel [-] (motor speed = a x flywheel speed).
    g : float
        Gravitational acceleration [m/s^2].
    b_v : float
        Viscous friction of the flywheel's bearing and the motor's brushes, a torque
        ``-b_v phi_dot`` on the flywheel joint [N m s/rad] (MuJoCo's joint ``damping``); 0, as in
        the paper, by default.
    tau_c : float
        Coulomb friction of the same, a torque of magnitude ``tau_c`` against ``phi_dot`` [N m]
        (MuJoCo's joint ``frictionloss``); 0 by default.

    The friction parameters may be zero (every other must be positive); at zero they leave the
    model exactly the paper's, and :meth:`to_dict` leaves them out.

    The motor driver's current limit, a property of the drive rather than of the plant, is a
    loop setting (:class:`sbtwb_sim.settings.LoopSettings`), though a ``[bike]`` table writes it.
    """

    I1: float = 0.1404
    h1: float = 0.15
    I2: float = 0.03289
    h2: float = 0.205
    m1: float = 10.024
    m2: float = 3.976
    Ke: float = 0.04215
    Km: float = 0.04215
    R: float = 0.267
    a: float = 1.0
    g: float = 9.81
    b_v: float = 0.0
    tau_c: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError("must be a number", key=f.name, value=value)
            if f.name in FRICTION_KEYS:
                if not math.isfinite(value) or value < 0.0:
                    raise InputError("must be finite and >= 0", key=f.name, value=value)
            elif not math.isfinite(value) or value <= 0.0:
                raise InputError("must be finite and positive", key=f.name, value=value)

    @property
    def total_inertia(self) -> float:
        """``A_ = m1 h1^2 + m2 h2^2 + I1 + I2`` [kg m^2], inertia about the contact line."""
        return self.m1 * self.h1**2 + self.m2 * self.h2**2 + self.I1 + self.I2

    @property
    def gravity_moment(self) -> float:
        """``B_ = m1 h1 + m2 h2`` [kg m], the first mass moment about the contact line."""
        return self.m1 * self.h1 + self.m2 * self.h2

    @property
    def has_friction(self) -> bool:
        """Whether the flywheel joint has any friction (``b_v`` or ``tau_c`` non-zero)."""
        return self.b_v > 0.0 or self.tau_c > 0.0

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{name: value}`` mapping (SI units); the friction
        parameters only when non-zero (so a frictionless bicycle reads as before they existed)."""
        return {k: float(v) for k, v in asdict(self).items() if k not in FRICTION_KEYS or v != 0.0}


PARAMETER_KEYS: tuple[str, ...] = tuple(f.name for f in fields(BikeParameters))
"""The keys of :class:`BikeParameters`."""

BIKE_KEYS: tuple[str, ...] = (*PARAMETER_KEYS, "current_limit_a")
"""The keys of a ``[bike]`` table: the parameters and the driver's current limit [A]."""

_TABLE_I = BikeParameters()


def bike_or_default(params: BikeParameters | None) -> BikeParameters:
    """``params``, or Table I's bicycle for None."""
    return _TABLE_I if params is None else params


def read_bike(
    table: Any,
    *,
    file: str | None,
    where: str,
    base: BikeParameters | None = None,
    keys: tuple[str, ...] = BIKE_KEYS,
    unknown: str | None = None,
) -> tuple[BikeParameters, float | None]:
    """The bicycle and the driver's current limit of a ``[bike]`` table, over ``base``.

    Parameters
    ----------
    table : dict
        The table as read from the file (``{"m1": 11.0, "current_limit_a": 20.0}``).
    file : str or None
        The file, for errors.
    where : str
        The table's dotted name, the prefix of every key in an error (``""``: none).
    base : BikeParameters, optional
        The parameters the table overrides (Table I by default).
    keys : tuple of str
        The allowed keys (:data:`BIKE_KEYS`, or :data:`PARAMETER_KEYS` without the limit).
    unknown : str, optional
        The error for an unknown key (default: ``unknown key (known in [TABLE]: ...)``).

    Returns
    -------
    params : BikeParameters
        The numbers as floats.
    current_limit_a : float or None
        The table's ``current_limit_a`` [A], None when absent.
    """
    check_keys(table, keys, file, where, unknown)
    prefix = f"{where}." if where else ""
    values = {k: v for k, v in table.items() if k != "current_limit_a"}
    try:
        params = replace(bike_or_default(base), **values)
        limit = check_current_limit(table.get("current_limit_a"), key="current_limit_a")
    except InputError as exc:
        raise in_file(exc, file, key=f"{prefix}{exc.key}") from None
    floats = {k: float(getattr(params, k)) for k in values}
    return (replace(params, **floats) if floats else params), limit


def load_parameters(path: str | Path) -> BikeParameters:
    """Read parameters from a TOML file with a ``[bike]`` table (or top-level keys).

    Missing keys take the paper's values. Unknown keys, non-numbers and non-positive values raise
    :class:`~sbtwb_sim.errors.InputError` naming the file, the key and the value.

    Parameters
    ----------
    path : str or Path
        TOML file, keys as the attribute names of :class:`BikeParameters` (SI units).
    """
    return read_parameter_file(path)[0]


def read_parameter_file(path: str | Path) -> tuple[BikeParameters, float | None]:
    """The bicycle and the driver's current limit [A] (None when absent) of a parameter file
    (see :func:`load_parameters`)."""
    path = Path(path)
    _, data = read_toml(path, "a parameter file (TOML, [bike] table)")
    table = data.get("bike", data)
    if not isinstance(table, dict):
        raise InputError("must be a table", file=str(path), key="bike", value=table)
    unknown = f"unknown parameter (known: {', '.join(sorted(BIKE_KEYS))})"
    return read_bike(table, file=str(path), where="", unknown=unknown)


def save_parameters(params: BikeParameters, path: str | Path) -> None:
    """Write parameters to a TOML file under a ``[bike]`` table (SI units), atomically."""
    write_atomic(path, tomli_w.dumps({"bike": params.to_dict()}))


def plant_matrices(params: BikeParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The matrices ``A, B, C, D`` of eq. (5) for the given parameters.

    Returns
    -------
    A : ndarray, shape (3, 3)
        State matrix [1/s and physical units of the states].
    B : ndarray, shape (3, 1)
        Input matrix, per volt.
    C : ndarray, shape (1, 3)
        Output matrix (theta).
    D : ndarray, shape (1, 1)
        Zero feed-through.
    """
    p = params
    j = p.total_inertia - p.I2  # frame inertia seen by the tilt equation [kg m^2]
    grav = p.gravity_moment * p.g / j  # [1/s^2]
    emf = p.a**2 * p.Km * p.Ke / (p.R * j)  # [1/s]
    drive = p.a * p.Km / (p.R * j)  # [rad/s^2/V]
    ratio = p.total_inertia / p.I2
    A = np.array(
        [
            [0.0, 1.0, 0.0],
            [grav, 0.0, emf],
            [-grav, 0.0, -emf * ratio],
        ]
    )
    B = np.array([[0.0], [-drive], [drive * ratio]])
    C = np.array([[1.0, 0.0, 0.0]])
    D = np.zeros((1, 1))
    return A, B, C, D


def linear_plant(params: BikeParameters | None = None) -> control.StateSpace:
    """The linear plant of eq. (5): input U [V], output theta [rad].

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I.

    Returns
    -------
    control.StateSpace
        Continuous-time, states ``[theta, theta_dot, phi_dot]``. Its transfer function has an exact
        zero at s = 0 (``C B = 0`` and ``C A B`` is the only non-zero Markov parameter's source), as
        eq. (6) does.
    """
    A, B, C, D = plant_matrices(bike_or_default(params))
    return control.ss(
        A,
        B,
        C,
        D,
        inputs=["U"],
        outputs=["theta"],
        states=["theta", "theta_dot", "phi_dot"],
        name="sbtwb_plant",
    )
