"""The MuJoCo loop's delay at the edge of stability against the delay margin (slow).

An independent check of both: the sensor delay at which the MuJoCo loop (1 kHz, Tustin, ideal
sensor, unlimited supply, 0.1 deg start) stops damping the bike, found by a bounded grid
search, against

- the delay margin ``sbtwb analyze`` reports (the continuous loop ``L = R P``): the sampled
  loop's zero-order hold adds half a period of lag, so the two agree within one sample;
- the delay margin of the discrete loop, computed here from python-control alone: the plant
  discretised with a zero-order hold, the controller with Tustin, ``PM / w_c`` at the gain
  crossover of ``L(e^{j w T})`` that gives the smallest delay.

"Stops damping": the peak |theta| over t in [8, 10] s against the one over [4, 6] s; the edge is
where their ratio crosses 1 (interpolated in its logarithm between grid points), a fall counts
as growth.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.commands.analyze import analyze_record
from sbtwb_sim.loop import simulate_batch
from sbtwb_sim.plant import BikeParameters, plant_matrices
from sbtwb_sim.sim.config import SimConfig

T = 1e-3
_ROWS = {
    "tilt_error": -np.eye(3)[0],
    "tilt": np.eye(3)[0],
    "tilt_rate": np.eye(3)[1],
    "wheel_speed": np.eye(3)[2],
}


def discrete_delay_margin(name: str) -> float:
    """The discrete loop's delay margin [s] (module docstring), by python-control."""
    system = controllers.load(name)
    A, B, _, _ = plant_matrices(BikeParameters())
    plant = control.c2d(control.ss(A, B, np.eye(3), np.zeros((3, 1))), T, "zoh")
    rd = control.c2d(system, T, "tustin")
    labels = [x if x in _ROWS else "tilt_error" for x in system.input_labels]
    S = np.array([_ROWS[x] for x in labels])
    w = np.linspace(0.5, 0.99 * math.pi / T, 200_000)
    pf = plant.frequency_response(w).frdata[:, 0, :]
    rf = rd.frequency_response(w).frdata[0, :, :]
    loop = -np.einsum("mw,mk,kw->w", rf, S, pf)
    mag = np.abs(loop)
    delays = []
    for i in np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0):
        f = (1.0 - mag[i]) / (mag[i + 1] - mag[i])
        wc = w[i] + f * (w[i + 1] - w[i])
        phase = np.angle(loop[i] * (loop[i + 1] / loop[i]) ** f)
        delays.append(((phase + math.pi) % (2 * math.pi)) / wc)
    return min(delays)


def mujoco_edge(name: str, around: float) -> float:
    """The delay [s] where the MuJoCo loop stops damping (module docstring), searched on a
    0.1 ms grid from ``around - 1.5 ms`` to ``around + 0.5 ms`` (one batch)."""
    delays = around + np.arange(-15, 6) * 1e-4
    configs = [
        SimConfig(
            duration_s=10.0, theta0_deg=0.1, supply_v=None, sensor_delay_s=d, settle_hold_s=0.0
        )
        for d in delays
    ]
    runs = simulate_batch(configs, controllers.load(name), name=name, poses=False)
    ratio = []
    for run in runs:
        tilt = np.abs(run.tilt_rad)
        ratio.append(
            math.inf if run.fall_time_s is not None else tilt[8000:].max() / tilt[4000:6000].max()
        )
    ratio = np.log(np.array(ratio))
    first = int(np.argmax(ratio > 0.0))
    assert 0 < first and ratio[first] > 0.0, ratio  # the edge lies inside the grid
    a, b = ratio[first - 1], ratio[first]
    f = 0.0 if not math.isfinite(b) else -a / (b - a)
    return float(delays[first - 1] + f * 1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp4", "designed_lqg"])
def test_mujoco_loses_the_bike_at_the_delay_margin(name: str) -> None:
    analyzed = analyze_record(name)["margins"]["delay_margin_s"]
    discrete = discrete_delay_margin(name)
    edge = mujoco_edge(name, analyzed)
    assert abs(edge - analyzed) <= T  # within one sample of sbtwb analyze's margin
    assert abs(edge - discrete) <= 0.1 * T  # and of the discrete loop's
    assert analyzed - discrete == pytest.approx(T / 2, abs=0.05 * T)  # the hold's half period
