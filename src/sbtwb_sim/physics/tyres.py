"""The tyres of the wheels model: spheroids with a crown, and where their contact point runs.

Each wheel's collision geom is an oblate spheroid (MuJoCo ellipsoid) with semi-axes ``(r, b,
r)``, ``b = sqrt(rho r)``: a body of revolution about the axle with rolling radius r whose
meridian has the curvature radius ``rho = b^2 / r`` at the tread (the tyre's crown radius).
MuJoCo has no torus; off the tread the spheroid's crown radius grows slowly
(:func:`spheroid_crown_radius`), where a torus would keep ``rho``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..wheel_parameters import WheelParameters

if TYPE_CHECKING:
    from ..task.result import RunResult

__all__ = ["spheroid_crown_radius", "tyre_semi_axes", "tyre_track"]


def tyre_semi_axes(wheels: WheelParameters) -> tuple[float, float]:
    """(rolling radius r, axial semi-axis b = sqrt(rho r)) of the tyre spheroid [m]."""
    r = wheels.wheel_radius_m
    return r, math.sqrt(wheels.crown_radius_m * r)


def spheroid_crown_radius(wheels: WheelParameters, lean_rad: float) -> float:
    """The tyre spheroid's crown radius at the contact point when leaning by ``lean_rad`` [m].

    The meridian is the ellipse ``(r cos t, b sin t)``; its normal makes the angle ``lean`` with the
    radial direction when ``tan t = (b / r) tan(lean)``, and the curvature radius there is
    ``(r^2 sin^2 t + b^2 cos^2 t)^(3/2) / (r b)`` (``b^2 / r = rho`` at lean 0).
    """
    r, b = tyre_semi_axes(wheels)
    t = math.atan((b / r) * math.tan(lean_rad))
    return (r**2 * math.sin(t) ** 2 + b**2 * math.cos(t) ** 2) ** 1.5 / (r * b)


def tyre_track(
    run: RunResult, wheels: WheelParameters | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lateral slip [m] and lift [m] of the tyres over a wheels-model run, from its body poses.

    The contact point of a spheroid tyre leaning by theta lies ``sin(theta) cos(theta) (b^2 -
    r^2) / H`` to the side of the hub, ``H = sqrt(r^2 cos^2 + b^2 sin^2)`` below it. Rolling on
    the crown without slip moves it by the meridian's arc length from the tread to the contact
    point; the *slip* is its lateral position less that arc (mean of the two wheels), from its
    value at the start. The *lift*
    is the rear hub's height less ``H`` (above zero: the tyre is off the floor; the rest sink is a
    few micrometres below zero).

    Parameters
    ----------
    run : RunResult
        A run of the wheels model (its ``body_names`` hold ``rear_wheel`` and ``front_wheel``).
    wheels : WheelParameters, optional
        The run's wheels (defaults).
    """
    w = wheels or WheelParameters()
    names = list(run.body_names)
    rear, front = names.index("rear_wheel"), names.index("front_wheel")
    pos = np.asarray(run.body_pos_m, dtype=float)
    hub_y = 0.5 * (pos[:, rear, 1] + pos[:, front, 1])
    hub_z = pos[:, rear, 2]
    th = np.asarray(run.tilt_rad, dtype=float)
    r, b = tyre_semi_axes(w)
    s, c = np.sin(th), np.cos(th)
    height = np.sqrt(r**2 * c**2 + b**2 * s**2)
    contact_y = hub_y + s * c * (b**2 - r**2) / height
    t_end = np.arctan(b / r * np.tan(th))  # parametric angle of the contact point
    u = np.linspace(0.0, 1.0, 65)
    t = t_end[:, None] * u[None, :]
    speed = np.sqrt(r**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2)
    arc = np.trapezoid(speed, t, axis=1)
    track = contact_y - arc
    return track - track[0], hub_z - height
