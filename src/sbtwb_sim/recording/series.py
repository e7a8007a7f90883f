"""Time series of one run, logged columnar (one ``send_columns`` call per entity).

Each series is a :class:`Series`: where it goes, which ``RunResult`` attribute it comes from, the
factor to its display unit and how it is drawn. The style (``rr.SeriesLines``: colour, name,
width) is logged once, static; the values go in one column against the ``sim_time`` timeline
(seconds, stored by Rerun as a duration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from ..task.result import RunResult
from .naming import Entities, lighter, packed

__all__ = [
    "OPTIONAL_IF_ZERO",
    "SERIES",
    "TIMELINE",
    "Series",
    "log_series",
    "series_for",
    "time_column",
]

#: The timeline every time series, event and pose is logged on [s].
TIMELINE = "sim_time"

_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Series:
    """One plotted quantity of a run.

    Attributes
    ----------
    root : str
        Entity path of the plot (``Entities.TILT``, ...); the run's label is appended.
    attribute : str
        The ``RunResult`` array it plots.
    scale : float
        Factor from the array's SI unit to the displayed unit (rad -> deg: 180/pi).
    suffix : str
        Extra path part after the label (``"commanded"``), or ``""``.
    legend : str
        Text after the controller's name in the legend (``"commanded"``), or ``""``.
    light : bool
        Draw in a lighter shade of the run's colour (the secondary line of a pair).
    width : float
        Line width [UI points].
    measured_of : str
        For a measured series: the true series' attribute. It is logged only when the two differ
        (a sensor model is on); ``""`` for series that are always logged.
    """

    root: str
    attribute: str
    scale: float = 1.0
    suffix: str = ""
    legend: str = ""
    light: bool = False
    width: float = 1.5
    measured_of: str = ""

    def path(self, label: str) -> str:
        """The entity path of this series for the run ``label``."""
        path = f"{self.root}/{label}"
        return f"{path}/{self.suffix}" if self.suffix else path


#: Everything plotted for each run, in logging order.
SERIES: tuple[Series, ...] = (
    Series(Entities.TILT, "tilt_rad", _DEG, width=2.0),
    Series(
        Entities.TILT_MEASURED,
        "tilt_measured_rad",
        _DEG,
        legend="measured",
        light=True,
        width=1.0,
        measured_of="tilt_rad",
    ),
    Series(Entities.TILT_RATE, "tilt_rate_rad_s", _DEG),
    Series(
        Entities.VOLTAGE,
        "voltage_cmd_v",
        suffix="commanded",
        legend="commanded",
        light=True,
        width=1.0,
    ),
    Series(Entities.VOLTAGE, "voltage_applied_v", suffix="applied", legend="applied", width=2.0),
    Series(Entities.WHEEL_SPEED, "wheel_speed_rad_s", width=2.0),
    Series(
        Entities.WHEEL_SPEED_MEASURED,
        "wheel_speed_measured_rad_s",
        legend="measured",
        light=True,
        width=1.0,
        measured_of="wheel_speed_rad_s",
    ),
    Series(Entities.CURRENT, "current_a"),
    Series(Entities.DISTURBANCE_FORCE, "disturbance_force_n"),
    Series(Entities.DISTURBANCE_TORQUE, "disturbance_torque_nm"),
)


#: Series left out when they are zero throughout (a run without that disturbance).
OPTIONAL_IF_ZERO = frozenset({"disturbance_force_n", "disturbance_torque_nm"})


def series_for(result: RunResult) -> list[Series]:
    """The series of :data:`SERIES` that ``result`` has.

    A measured series only when it differs from the true one (a sensor model is on); a
    disturbance series only when it is not zero throughout.
    """
    chosen = []
    for series in SERIES:
        if series.attribute in OPTIONAL_IF_ZERO:
            if not np.any(np.asarray(getattr(result, series.attribute)) != 0.0):
                continue
        if series.measured_of:
            measured = np.asarray(getattr(result, series.attribute))
            true = np.asarray(getattr(result, series.measured_of))
            if measured.shape == true.shape and np.array_equal(measured, true, equal_nan=True):
                continue
        chosen.append(series)
    return chosen


def time_column(time_s: np.ndarray) -> rr.TimeColumn:
    """The ``sim_time`` index of a run's samples [s]."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(time_s, dtype=np.float64))


def log_series(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    color: tuple[int, int, int],
    *,
    display_name: str | None = None,
    series: Sequence[Series] | None = None,
) -> list[str]:
    """Log every time series of one run.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    result : RunResult
        The run.
    label : str
        Its entity-path label (see :func:`.naming.make_labels`).
    color : (int, int, int)
        Its colour, 0-255.
    display_name : str, optional
        The name in the legends (default: ``label``).
    series : sequence of Series, optional
        What to log (default: :func:`series_for`).

    Returns
    -------
    list of str
        The entity paths written.
    """
    name = display_name or label
    index = time_column(result.time_s)
    written = []
    for item in series if series is not None else series_for(result):
        path = item.path(label)
        values = np.asarray(getattr(result, item.attribute), dtype=np.float64) * item.scale
        shade = lighter(color) if item.light else color
        legend = f"{name} {item.legend}" if item.legend else name
        rec.log(
            path,
            rr.SeriesLines(colors=packed(shade), names=[legend], widths=[item.width]),
            static=True,
        )
        rec.send_columns(path, indexes=[index], columns=rr.Scalars.columns(scalars=values))
        written.append(path)
    return written
