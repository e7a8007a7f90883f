"""The optimiser's variables: the entries of eq. (5) the log determines, and their bicycle.

The fit moves the combinations that the signals depend on (``fit`` module docstring): the
gravity term ``A21 = B g / J``, the drive ``B2 = a K / (R J)``, the back-EMF term ``A23 = (a^2
K^2 / R + b_v) / J``, the frame-to-flywheel inertia ratio ``J / I2`` and the Coulomb term
``tau_c / J`` (with the current logged also ``R`` and the viscous term ``b_v / J``). The
readings are close to linear in these over a short window, so Gauss-Newton steps in them are
good far from the optimum, where steps in the masses and inertias themselves (of which the
signals see ratios only) are not. Each set of values maps back to one bicycle: with ``J = a K /
(R B2)``,

    a K = (A23 - b_v / J) / B2,   B = A21 J / g,   I2 = J / (J / I2),   A = J + I2,

and ``b_v`` held at the prior (no current) makes ``a K`` the larger root of ``(a K)^2 - (A23 /
B2) a K + b_v R = 0``.
"""

from __future__ import annotations

import math

__all__ = ["DYNAMIC_VARIABLES", "from_physical", "to_physical"]

DYNAMIC_VARIABLES: tuple[str, ...] = ("A21", "B2", "A23", "J_over_I2", "tau_c_J", "R", "b_v_J")
"""The variables a rollout depends on, in the vector's order (``R`` and ``b_v_J`` only when
the current is logged)."""


def from_physical(values: dict[str, float], g: float, a: float) -> dict[str, float]:
    """The variables of physical values (``B``, ``A``, ``I2``, ``K``, ``R``, ``b_v``,
    ``tau_c``; SI)."""
    j = values["A"] - values["I2"]
    k = values["K"]
    return {
        "A21": values["B"] * g / j,
        "B2": a * k / (values["R"] * j),
        "A23": (a * a * k * k / values["R"] + values["b_v"]) / j,
        "J_over_I2": j / values["I2"],
        "tau_c_J": values["tau_c"] / j,
        "R": values["R"],
        "b_v_J": values["b_v"] / j,
    }


def to_physical(
    variables: dict[str, float], g: float, a: float, held_b_v: float | None
) -> dict[str, float]:
    """The physical values of the variables (module docstring); ``held_b_v`` [N m s/rad] is
    the viscous friction when it is held (then ``b_v_J`` is not used)."""
    b2, a23, r = variables["B2"], variables["A23"], variables["R"]
    if held_b_v is None:
        ak = (a23 - variables["b_v_J"]) / b2
    else:
        ratio = a23 / b2
        ak = 0.5 * (ratio + math.sqrt(max(ratio * ratio - 4.0 * held_b_v * r, 0.0)))
    ak = max(ak, 1e-9)
    j = ak / (r * b2)
    i2 = j / variables["J_over_I2"]
    return {
        "B": variables["A21"] * j / g,
        "A": j + i2,
        "I2": i2,
        "K": ak / a,
        "R": r,
        "b_v": variables["b_v_J"] * j if held_b_v is None else held_b_v,
        "tau_c": variables["tau_c_J"] * j,
    }
