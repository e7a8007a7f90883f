"""The linearised Whipple-Carvallo bicycle of Meijaard, Papadopoulos, Ruina and Schwab (2007).

J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab, "Linearized dynamics equations for the
balance and steer of a bicycle: a benchmark and review", Proc. R. Soc. A 463 (2007) 1955-1982,
doi 10.1098/rspa.2007.1857.

Four rigid bodies (rear wheel R, rear frame with rider B, front frame with handlebar H, front
wheel F), knife-edge wheels rolling without slip on a level floor. The lean angle phi and the
steer angle delta obey, for small motions about straight running at forward speed v,

    M q_ddot + v C1 q_dot + (g K0 + v^2 K2) q = f,      q = [phi, delta],

with M, C1, K0, K2 from the 25 parameters of the paper's Table 1 by the formulae of its Appendix A
(:func:`linear_matrices`). Axes as in the paper: x forward, y to the right, z down, the origin at
the rear wheel's contact point; heights of the mass centres are therefore negative.

Parameter files (``params/benchmark_bicycle.toml`` is the benchmark) hold one key per symbol of
Table 1, SI units, every key required, no other keys (:func:`load_bicycle`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import read_toml
from ..paths import project_root
from ..schema import Key, check_keys, in_file
from .speeds import Mode, crossing_speed

__all__ = [
    "BICYCLE_KEYS",
    "SCAN_SPEEDS_M_S",
    "BenchmarkBicycle",
    "benchmark_path",
    "capsize_speed",
    "eigenvalues",
    "linear_matrices",
    "load_bicycle",
    "weave_speed",
]

SCAN_SPEEDS_M_S: tuple[float, ...] = tuple(round(0.1 * i, 10) for i in range(201))
"""The grid on which :func:`weave_speed` and :func:`capsize_speed` bracket their roots: 0 to
20 m/s every 0.1 m/s [m/s]."""

_POSITIVE = "w rR mR IRxx IRyy mB IBxx IByy IBzz mH IHxx IHyy IHzz rF mF IFxx IFyy g".split()
"""The parameters that must be finite and positive (lengths, masses, moments of inertia, g)."""


@dataclass(frozen=True)
class BenchmarkBicycle:
    """The parameters of Meijaard et al. (2007), Table 1 (SI units, the paper's axes).

    Attributes
    ----------
    w, c : float
        Wheelbase and trail [m]; the trail is positive when the front contact point lies behind
        the point where the steering axis meets the floor.
    lam : float
        Steer axis tilt from the vertical [rad] (pi/2 minus the head angle).
    g : float
        Gravitational acceleration [m/s^2].
    rR, mR, IRxx, IRyy : float
        Rear wheel: radius [m], mass [kg], diametral and polar moments of inertia [kg m^2].
    xB, zB, mB, IBxx, IByy, IBzz, IBxz : float
        Rear body and frame (with the rider): mass centre [m], mass [kg], inertia tensor about the
        mass centre [kg m^2].
    xH, zH, mH, IHxx, IHyy, IHzz, IHxz : float
        Front frame and handlebar: the same.
    rF, mF, IFxx, IFyy : float
        Front wheel: as the rear wheel.

    Raises
    ------
    InputError
        A value that is not a finite number, or a parameter set no bicycle can have (see
        :func:`check_bicycle`), naming the key and the value.
    """

    w: float
    c: float
    lam: float
    g: float
    rR: float
    mR: float
    IRxx: float
    IRyy: float
    xB: float
    zB: float
    mB: float
    IBxx: float
    IByy: float
    IBzz: float
    IBxz: float
    xH: float
    zH: float
    mH: float
    IHxx: float
    IHyy: float
    IHzz: float
    IHxz: float
    rF: float
    mF: float
    IFxx: float
    IFyy: float

    def __post_init__(self) -> None:
        for spec in BICYCLE_KEYS:
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name), spec.name))
        check_bicycle(self)


BICYCLE_KEYS: tuple[Key, ...] = tuple(
    Key(f.name, "float", lo=0.0, lo_open=True, required=True)
    if f.name in _POSITIVE
    else Key(f.name, "float", required=True)
    for f in fields(BenchmarkBicycle)
)
"""The keys of a parameter file, one per symbol of Table 1, with their sign (all required)."""


def _fail(key: str, value: float, message: str) -> InputError:
    return InputError(message, key=key, value=value, has_value=True)


def _check_geometry(p: BenchmarkBicycle) -> None:
    """Steer axis tilt inside (0, pi/2), a trail the frames can have, mass centres above the
    floor."""
    if not 0.0 < p.lam < math.pi / 2:
        raise _fail("lam", p.lam, "steer axis tilt must lie in (0, pi/2) rad (head angle too)")
    if abs(p.c) >= p.w:
        raise _fail(
            "c",
            p.c,
            f"impossible trail: |c| must be below the wheelbase w = {p.w:g} m (the steering axis "
            "would meet the floor behind the rear contact point, or a wheelbase or more ahead "
            "of the front one)",
        )
    for key in ("zB", "zH"):
        if getattr(p, key) >= 0.0:
            raise _fail(key, getattr(p, key), "a mass centre must lie above the floor (z < 0)")


def _principal(ixx: float, iyy: float, izz: float, ixz: float) -> tuple[float, float, float]:
    """The principal moments of a tensor with the x-z plane as its plane of symmetry."""
    mean, half = 0.5 * (ixx + izz), math.hypot(0.5 * (ixx - izz), ixz)
    return mean + half, iyy, mean - half


def _check_body(p: BenchmarkBicycle, body: str, name: str) -> None:
    """A frame's inertia tensor positive definite, its principal moments a rigid body's."""
    ixx, iyy, izz, ixz = (getattr(p, f"I{body}{a}") for a in ("xx", "yy", "zz", "xz"))
    det = ixx * izz - ixz**2
    if det <= 0.0:
        raise _fail(
            f"I{body}xz",
            ixz,
            f"the {name}'s inertia tensor is not positive definite "
            f"(I{body}xx I{body}zz - I{body}xz^2 = {det:.6g} <= 0)",
        )
    first, second, third = _principal(ixx, iyy, izz, ixz)
    total = first + second + third
    for moment, key in ((first, f"I{body}xx"), (second, f"I{body}yy"), (third, f"I{body}zz")):
        if 2.0 * moment > total * (1.0 + 1e-12):
            raise _fail(
                key,
                getattr(p, key),
                f"the {name}'s principal moments {first:.6g}, {second:.6g}, {third:.6g} kg m^2 "
                "break the triangle inequality (no rigid body has them)",
            )


def _check_wheel(p: BenchmarkBicycle, wheel: str, name: str) -> None:
    """A wheel's polar moment at most twice its diametral one (a body's triangle inequality)."""
    ixx, iyy = getattr(p, f"I{wheel}xx"), getattr(p, f"I{wheel}yy")
    if iyy > 2.0 * ixx * (1.0 + 1e-12):
        raise _fail(
            f"I{wheel}yy",
            iyy,
            f"the {name}'s polar moment exceeds twice its diametral moment "
            f"I{wheel}xx = {ixx:g} kg m^2 (no rigid wheel has it)",
        )


def check_bicycle(p: BenchmarkBicycle) -> None:
    """Reject a parameter set that no bicycle can have.

    Besides the signs of :data:`BICYCLE_KEYS`: the steer axis tilt inside (0, pi/2) rad; the
    trail below the wheelbase in magnitude; the mass centres of the frames above the floor; each
    frame's inertia tensor positive definite with principal moments obeying the triangle
    inequality; each wheel's polar moment at most twice its diametral one.

    Raises
    ------
    InputError
        The first violation, naming the key and its value.
    """
    _check_geometry(p)
    _check_body(p, "B", "rear frame")
    _check_body(p, "H", "front frame")
    _check_wheel(p, "R", "rear wheel")
    _check_wheel(p, "F", "front wheel")


def benchmark_path() -> Path:
    """The benchmark's parameter file, ``params/benchmark_bicycle.toml``."""
    return project_root() / "params" / "benchmark_bicycle.toml"


def load_bicycle(path: str | Path | None = None) -> BenchmarkBicycle:
    """Read a parameter file (one key per symbol of Table 1, SI units, all required).

    Parameters
    ----------
    path : str or Path, optional
        The TOML file; default: the benchmark (:func:`benchmark_path`).

    Raises
    ------
    InputError
        An unreadable file, an unknown or missing key, a value that is not a number or no
        bicycle can have: one line naming the file, the key and the value.
    """
    path = benchmark_path() if path is None else Path(path)
    _, data = read_toml(path, "a bicycle parameter file (TOML)")
    names = [spec.name for spec in BICYCLE_KEYS]
    unknown = f"unknown parameter (known: the symbols of Table 1, {', '.join(names)})"
    check_keys(data, names, str(path), "", unknown)
    for name in names:
        if name not in data:
            raise InputError("missing (required)", file=str(path), key=name)
    try:
        return BenchmarkBicycle(**data)
    except InputError as exc:
        raise in_file(exc, str(path)) from None


def _composites(p: BenchmarkBicycle) -> dict[str, float]:
    """The whole bicycle's and the front assembly's mass properties (Appendix A)."""
    mT = p.mR + p.mB + p.mH + p.mF
    xT = (p.xB * p.mB + p.xH * p.mH + p.w * p.mF) / mT
    zT = (-p.rR * p.mR + p.zB * p.mB + p.zH * p.mH - p.rF * p.mF) / mT
    ITxx = (
        p.IRxx + p.IBxx + p.IHxx + p.IFxx
        + p.mR * p.rR**2 + p.mB * p.zB**2 + p.mH * p.zH**2 + p.mF * p.rF**2
    )  # fmt: skip
    ITxz = p.IBxz + p.IHxz - p.mB * p.xB * p.zB - p.mH * p.xH * p.zH + p.mF * p.w * p.rF
    ITzz = p.IRxx + p.IBzz + p.IHzz + p.IFxx + p.mB * p.xB**2 + p.mH * p.xH**2 + p.mF * p.w**2
    mA = p.mH + p.mF
    xA = (p.xH * p.mH + p.w * p.mF) / mA
    zA = (p.zH * p.mH - p.rF * p.mF) / mA
    IAxx = p.IHxx + p.IFxx + p.mH * (p.zH - zA) ** 2 + p.mF * (p.rF + zA) ** 2
    IAxz = p.IHxz - p.mH * (p.xH - xA) * (p.zH - zA) + p.mF * (p.w - xA) * (p.rF + zA)
    IAzz = p.IHzz + p.IFxx + p.mH * (p.xH - xA) ** 2 + p.mF * (p.w - xA) ** 2
    sl, cl = math.sin(p.lam), math.cos(p.lam)
    uA = (xA - p.w - p.c) * cl - zA * sl
    return {
        "mT": mT, "xT": xT, "zT": zT, "ITxx": ITxx, "ITxz": ITxz, "ITzz": ITzz, "mA": mA,
        "uA": uA,
        "IAll": mA * uA**2 + IAxx * sl**2 + 2 * IAxz * sl * cl + IAzz * cl**2,
        "IAlx": -mA * uA * zA + IAxx * sl + IAxz * cl,
        "IAlz": mA * uA * xA + IAxz * sl + IAzz * cl,
        "mu": p.c / p.w * cl,
        "SR": p.IRyy / p.rR, "SF": p.IFyy / p.rF,
    }  # fmt: skip


def linear_matrices(
    params: BenchmarkBicycle,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The matrices of ``M q_ddot + v C1 q_dot + (g K0 + v^2 K2) q = f`` by the formulae of
    Appendix A.

    Returns
    -------
    M : ndarray, shape (2, 2)
        Mass matrix [kg m^2].
    C1 : ndarray, shape (2, 2)
        Velocity-sensitivity matrix, multiplied by v [kg m].
    K0 : ndarray, shape (2, 2)
        Gravity stiffness, multiplied by g [kg m].
    K2 : ndarray, shape (2, 2)
        Velocity stiffness, multiplied by v^2 [kg].
    """
    p, k = params, _composites(params)
    sl, cl = math.sin(p.lam), math.cos(p.lam)
    mu, mT, zT = k["mu"], k["mT"], k["zT"]
    ST = k["SR"] + k["SF"]
    SA = k["mA"] * k["uA"] + mu * mT * k["xT"]
    M = np.array(
        [
            [k["ITxx"], k["IAlx"] + mu * k["ITxz"]],
            [k["IAlx"] + mu * k["ITxz"], k["IAll"] + 2 * mu * k["IAlz"] + mu**2 * k["ITzz"]],
        ]
    )
    K0 = np.array([[mT * zT, -SA], [-SA, -SA * sl]])
    K2 = np.array([[0.0, (ST - mT * zT) / p.w * cl], [0.0, (SA + k["SF"] * sl) / p.w * cl]])
    C1 = np.array(
        [
            [0.0, mu * ST + k["SF"] * cl + k["ITxz"] / p.w * cl - mu * mT * zT],
            [-(mu * ST + k["SF"] * cl), k["IAlz"] / p.w * cl + mu * (SA + k["ITzz"] / p.w * cl)],
        ]
    )
    return M, C1, K0, K2


def _state_matrix_at(params: BenchmarkBicycle) -> Callable[[float], np.ndarray]:
    """``v -> A(v)`` of :func:`state_matrix`, with the matrices computed once."""
    M, C1, K0, K2 = linear_matrices(params)
    gravity, speed2, speed1 = (np.linalg.solve(M, X) for X in (params.g * K0, K2, C1))
    top = np.hstack([np.zeros((2, 2)), np.eye(2)])

    def at(v: float) -> np.ndarray:
        return np.vstack([top, np.hstack([-(gravity + v**2 * speed2), -v * speed1])])

    return at


def state_matrix(params: BenchmarkBicycle, v: float) -> np.ndarray:
    """The first-order form ``x_dot = A x`` of the equations of motion,
    ``x = [phi, delta, phi_dot, delta_dot]``.

    Parameters
    ----------
    v : float
        Forward speed [m/s].

    Returns
    -------
    ndarray, shape (4, 4)
        A [1/s, 1/s^2].
    """
    return _state_matrix_at(params)(float(v))


def eigenvalues(params: BenchmarkBicycle, v: float) -> np.ndarray:
    """The four lean-steer eigenvalues at forward speed ``v`` [m/s] (g from ``params``).

    Returns
    -------
    ndarray of complex, shape (4,)
        The eigenvalues [1/s], sorted by real part, then imaginary part.
    """
    return _sorted_eigenvalues(state_matrix(params, v))


def _sorted_eigenvalues(a: np.ndarray) -> np.ndarray:
    return np.sort_complex(np.linalg.eigvals(a).astype(complex))


def _crossing(params: BenchmarkBicycle, mode: Mode) -> float | None:
    at = _state_matrix_at(params)
    return crossing_speed(lambda v: _sorted_eigenvalues(at(v)), mode, SCAN_SPEEDS_M_S)


def weave_speed(params: BenchmarkBicycle) -> float | None:
    """The speed above which the weave mode is stable [m/s] (:mod:`sbtwb_sim.bicycle.speeds`,
    searched over :data:`SCAN_SPEEDS_M_S`); None when it has none there."""
    return _crossing(params, "weave")


def capsize_speed(params: BenchmarkBicycle) -> float | None:
    """The speed above which the capsize mode is unstable [m/s] (as :func:`weave_speed`)."""
    return _crossing(params, "capsize")
