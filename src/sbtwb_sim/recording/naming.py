"""Entity paths, run labels and colours shared by every part of a recording.

Every run of a recording gets a *label*: the controller's name, made safe for an entity path
(letters, digits, ``_``, ``-`` and ``.``), with ``_2``, ``_3``, ... appended when a name repeats
(a sweep runs the same controller several times). The label is the last part of each of its
entity paths, so that one controller's series sit side by side with the others' in one plot.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

import numpy as np

__all__ = [
    "PALETTE",
    "Entities",
    "color_of",
    "lighter",
    "make_labels",
    "packed",
    "safe_part",
]

#: One colour per run, in order (Okabe-Ito, readable by colour-blind viewers; then a few more).
PALETTE: tuple[tuple[int, int, int], ...] = (
    (0, 114, 178),  # blue
    (213, 94, 0),  # vermillion
    (0, 158, 115),  # bluish green
    (204, 121, 167),  # reddish purple
    (230, 159, 0),  # orange
    (86, 180, 233),  # sky blue
    (140, 86, 75),  # brown
    (127, 127, 127),  # grey
    (188, 189, 34),  # olive
    (23, 190, 207),  # cyan
)

_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


def safe_part(name: str) -> str:
    """``name`` as one entity-path part: runs of other characters become ``_``."""
    part = _UNSAFE.sub("_", name).strip("_")
    return part or "run"


def make_labels(names: Iterable[str], taken: Iterable[str] = ()) -> list[str]:
    """Unique entity-path labels for runs named ``names``.

    Parameters
    ----------
    names : iterable of str
        The controllers' names, in run order.
    taken : iterable of str
        Labels already in use (earlier runs of the same recording).

    Returns
    -------
    list of str
        ``safe_part(name)``, suffixed ``_2``, ``_3``, ... where it would repeat.
    """
    used = set(taken)
    labels: list[str] = []
    for name in names:
        base = safe_part(name)
        label, k = base, 1
        while label in used:
            k += 1
            label = f"{base}_{k}"
        used.add(label)
        labels.append(label)
    return labels


def color_of(index: int) -> tuple[int, int, int]:
    """The colour of the ``index``-th run (0-based), the same in every plot and in 3D."""
    return PALETTE[index % len(PALETTE)]


def lighter(color: tuple[int, int, int], amount: float = 0.5) -> tuple[int, int, int]:
    """``color`` blended towards white by ``amount`` (0: unchanged, 1: white)."""
    r, g, b = (round(c + (255 - c) * amount) for c in color)
    return (r, g, b)


def packed(color: tuple[int, int, int], alpha: int = 255) -> np.ndarray:
    """``color`` as Rerun's packed ``0xRRGGBBAA`` (a one-element uint32 array: the fast path)."""
    r, g, b = color
    return np.array([(r << 24) | (g << 16) | (b << 8) | alpha], dtype=np.uint32)


class Entities:
    """The entity paths of a recording (all absolute).

    Time series, one entity per run (``<label>``), all on the ``sim_time`` timeline:

    ===============================================  ======================================
    ``/plots/tilt_deg/<label>``                      true tilt theta [deg]
    ``/plots/tilt_measured_deg/<label>``             the tilt the controller saw [deg]
                                                     (only when it differs: a sensor model)
    ``/plots/tilt_rate_deg_s/<label>``               theta_dot [deg/s]
    ``/plots/voltage_v/<label>/commanded``           controller output [V]
    ``/plots/voltage_v/<label>/applied``             after the supply limit and delay [V]
    ``/plots/wheel_speed_rad_s/<label>``             flywheel speed phi_dot [rad/s]
    ``/plots/wheel_speed_measured_rad_s/<label>``    encoder estimate [rad/s] (sensor model)
    ``/plots/current_a/<label>``                     motor current [A]
    ``/plots/disturbance_force_n/<label>``           lateral disturbance force [N]
    ``/plots/disturbance_torque_nm/<label>``         its moment plus the payload's lean torque
                                                     [N m] (each only when not zero throughout)
    ===============================================  ======================================

    Events: ``/events/<label>`` (text log). 3D: ``/world/<label>`` (static sideways offset),
    ``/world/<label>/<body>`` (one transform per logged step, geoms static below it:
    ``geoms/<kind>``, the flywheel's ``mark`` if the model has none),
    ``/world/<label>/<frame body>/disturbance`` (arrows), ``/world/<label>/<frame body>/payload``,
    ``/world/<label>/name`` (name tag), ``/world/ground``. Static properties:
    ``/properties/scenario``, ``/properties/run``, ``/properties/version``,
    ``/properties/controllers/<label>``, ``/properties/results/<label>``,
    ``/properties/configs/<label>`` (a run whose configuration is not the scenario's own).
    """

    PLOTS = "/plots"
    WORLD = "/world"
    EVENTS = "/events"
    PROPERTIES = "/properties"

    TILT = "/plots/tilt_deg"
    TILT_MEASURED = "/plots/tilt_measured_deg"
    TILT_RATE = "/plots/tilt_rate_deg_s"
    VOLTAGE = "/plots/voltage_v"
    WHEEL_SPEED = "/plots/wheel_speed_rad_s"
    WHEEL_SPEED_MEASURED = "/plots/wheel_speed_measured_rad_s"
    CURRENT = "/plots/current_a"
    DISTURBANCE_FORCE = "/plots/disturbance_force_n"
    DISTURBANCE_TORQUE = "/plots/disturbance_torque_nm"

    GROUND = "/world/ground"
    SCENARIO = "/properties/scenario"
    RUN = "/properties/run"
    VERSION = "/properties/version"
    CONTROLLERS = "/properties/controllers"
    CONFIGS = "/properties/configs"
    RESULTS = "/properties/results"

    @staticmethod
    def world(label: str) -> str:
        """Root of one run's bicycle: ``/world/<label>``."""
        return f"/world/{label}"

    @staticmethod
    def body(label: str, body: str) -> str:
        """One body of one run's bicycle: ``/world/<label>/<body>``."""
        return f"/world/{label}/{safe_part(body)}"

    @staticmethod
    def events(label: str) -> str:
        """One run's event log: ``/events/<label>``."""
        return f"/events/{label}"
