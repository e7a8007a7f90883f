"""The default layout of a recording in the Rerun viewer.

Left, three stacked time-series panels sharing the ``sim_time`` axis: the tilt theta [deg]
(the true tilt of every controller, the measured one in a lighter shade when a sensor model is
on), the motor voltage [V] (applied: solid; commanded: lighter) and the
flywheel speed [rad/s]. Right, the 3D view of the bicycles side by side above the event log, with
tabs for the motor current, the tilt rate, the disturbance and the static properties. The time
panel is collapsed to its play bar (``sim_time``); the events show as ticks on it when expanded.
"""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

from .naming import Entities
from .scene import Layout
from .series import TIMELINE

__all__ = ["default_blueprint"]


def _eye(layout: Layout | None, runs: int) -> rrb.EyeControls3D | None:
    """A camera in front of the row of bicycles, looking along their length, a little above."""
    if layout is None:
        return None
    runs = max(runs, 1)
    center = np.array([0.0, 0.0, 0.5 * layout.height_m])
    width = layout.spacing_m * (runs - 1) + 1.0
    distance = max(1.6, 0.75 * width)
    position = center - layout.length_axis * distance + np.array([0.0, 0.0, 0.3 * distance])
    return rrb.EyeControls3D(position=position, look_target=center, eye_up=[0.0, 0.0, 1.0])


def default_blueprint(layout: Layout | None = None, runs: int = 1) -> rrb.Blueprint:
    """The blueprint sent with every recording.

    Parameters
    ----------
    layout : Layout, optional
        Where the bicycles stand (places the 3D camera); None leaves the camera to the viewer.
    runs : int
        How many bicycles stand in the row.
    """
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=Entities.PLOTS,
            contents=[f"{Entities.TILT}/**", f"{Entities.TILT_MEASURED}/**"],
            name="Tilt θ [deg]",
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True),
        ),
        rrb.TimeSeriesView(
            origin=Entities.VOLTAGE,
            name="Motor voltage U [V] (applied; commanded lighter)",
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True),
        ),
        rrb.TimeSeriesView(
            origin=Entities.PLOTS,
            contents=[f"{Entities.WHEEL_SPEED}/**", f"{Entities.WHEEL_SPEED_MEASURED}/**"],
            name="Flywheel speed φ̇ [rad/s]",
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True),
        ),
        name="Time series",
    )
    more = rrb.Tabs(
        rrb.TextLogView(origin=Entities.EVENTS, name="Events"),
        rrb.TimeSeriesView(origin=Entities.CURRENT, name="Motor current [A]"),
        rrb.TimeSeriesView(origin=Entities.TILT_RATE, name="Tilt rate [deg/s]"),
        rrb.TimeSeriesView(origin=f"{Entities.PLOTS}/steer_deg", name="Steer angle δ [deg]"),
        rrb.TimeSeriesView(origin=f"{Entities.PLOTS}/path_m", name="Path on the ground x, y [m]"),
        rrb.TimeSeriesView(origin=Entities.DISTURBANCE_FORCE, name="Disturbance force [N]"),
        rrb.TimeSeriesView(origin=Entities.DISTURBANCE_TORQUE, name="Disturbance torque [N m]"),
        rrb.TextDocumentView(origin=Entities.SCENARIO, name="Scenario"),
        rrb.TextDocumentView(origin=Entities.CONTROLLERS, name="Controllers"),
        rrb.DataframeView(origin=Entities.RESULTS, name="Results"),
        name="Details",
    )
    world = rrb.Vertical(
        rrb.Spatial3DView(
            origin=Entities.WORLD, name="Bicycles (3D)", eye_controls=_eye(layout, runs)
        ),
        more,
        row_shares=[3, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(plots, world, column_shares=[1, 1]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        collapse_panels=False,
    )
