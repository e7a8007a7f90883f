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
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import control
import numpy as np

from .errors import InputError
from .fileio import read_toml

__all__ = ["BikeParameters", "linear_plant", "load_parameters", "save_parameters"]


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
    current_limit_a : float or None
        The motor driver's current limit I_max [A]; None (the default) is Table I's motor driven
        without one. It is a property of the drive, not of the linear plant: the simulation loop
        clamps the applied voltage into ``[a K phi_dot - R I_max, a K phi_dot + R I_max]``
        (:mod:`sbtwb_sim.sim.loop`).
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
    current_limit_a: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "current_limit_a" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError("must be a number", key=f.name, value=value)
            if not math.isfinite(value) or value <= 0.0:
                raise InputError("must be finite and positive", key=f.name, value=value)

    @property
    def total_inertia(self) -> float:
        """``A_ = m1 h1^2 + m2 h2^2 + I1 + I2`` [kg m^2], inertia about the contact line."""
        return self.m1 * self.h1**2 + self.m2 * self.h2**2 + self.I1 + self.I2

    @property
    def gravity_moment(self) -> float:
        """``B_ = m1 h1 + m2 h2`` [kg m], the first mass moment about the contact line."""
        return self.m1 * self.h1 + self.m2 * self.h2

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{name: value}`` mapping (SI units); an unset
        ``current_limit_a`` is left out."""
        return {k: float(v) for k, v in asdict(self).items() if v is not None}


def load_parameters(path: str | Path) -> BikeParameters:
    """Read parameters from a TOML file with a ``[bike]`` table (or top-level keys).

    Missing keys take the paper's values. Unknown keys, non-numbers and non-positive values raise
    :class:`~sbtwb_sim.errors.InputError` naming the file, the key and the value.

    Parameters
    ----------
    path : str or Path
        TOML file, keys as the attribute names of :class:`BikeParameters` (SI units).
    """
    path = Path(path)
    _, data = read_toml(path, "a parameter file (TOML, [bike] table)")
    table = data.get("bike", data)
    if not isinstance(table, dict):
        raise InputError("must be a table", file=str(path), key="bike", value=table)
    known = {f.name for f in fields(BikeParameters)}
    for key, value in table.items():
        if key not in known:
            raise InputError(
                f"unknown parameter (known: {', '.join(sorted(known))})",
                file=str(path),
                key=key,
                value=value,
            )
    try:
        return BikeParameters(**table)
    except InputError as exc:
        raise InputError(exc.message, file=str(path), key=exc.key, value=exc.value) from None


def save_parameters(params: BikeParameters, path: str | Path) -> None:
    """Write parameters to a TOML file under a ``[bike]`` table (SI units), atomically."""
    import tomli_w

    from .fileio import write_atomic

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
    A, B, C, D = plant_matrices(params or BikeParameters())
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
