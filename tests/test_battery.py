"""The battery as the drive's supply, and the run's energy, mean power and peak current.

Expected values: the ideal supply's own run (a battery without resistance at full charge is
that supply), the battery's circuit equation (the terminal voltage of a source E behind R_b
delivering the power P), and an independent integral of U i over the recorded samples with
numpy's trapezoid rule on the piecewise-linear current of each held period.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate_batch
from sbtwb_sim.physics.drive import motor_constant
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.settings import BatteryConfig
from sbtwb_sim.sim.config import Push, SimConfig

PUSHED = SimConfig(
    duration_s=0.6,
    theta0_deg=0.8,
    settle_hold_s=0.0,
    pushes=(Push(0.2, 20.0, 0.05, 0.4),),
)


def _runs(*configs: SimConfig, name: str = "paper_dpp4"):
    return simulate_batch(list(configs), controllers.load(name), name=name)


def test_a_battery_without_resistance_at_full_charge_is_the_ideal_supply() -> None:
    battery = replace(PUSHED, loop=replace(PUSHED.loop, battery=BatteryConfig(ocv_v=15.0)))
    ideal, on_battery = _runs(PUSHED, battery)
    assert np.max(np.abs(ideal.voltage_applied_v)) == 15.0  # the supply bounds the run
    for field in ("tilt_rad", "voltage_cmd_v", "voltage_applied_v", "wheel_speed_rad_s"):
        np.testing.assert_array_equal(getattr(ideal, field), getattr(on_battery, field))
    assert on_battery.energy_j == ideal.energy_j


def test_the_terminal_voltage_sags_with_the_current() -> None:
    """Where the supply clips, the driver is at full duty: battery and winding in series,
    ``i = (V_t - e_b) / R`` and ``V_t = E - R_b i``, so ``V_t = (E R + R_b e_b) / (R + R_b)``
    (and the mirror image for a negative voltage)."""
    r_b = 0.5
    flat = BatteryConfig(ocv_v=15.0, internal_resistance_ohm=r_b)
    run, ideal = _runs(replace(PUSHED, loop=replace(PUSHED.loop, battery=flat)), PUSHED)
    params = BikeParameters()
    e_b = params.a * motor_constant(params) * run.wheel_speed_rad_s
    u, r = run.voltage_applied_v, params.R
    full = np.flatnonzero(np.abs(u) < np.abs(run.voltage_cmd_v))
    assert full.size > 10
    sign = np.sign(u[full])
    expected = sign * (15.0 * r + sign * r_b * e_b[full]) / (r + r_b)
    np.testing.assert_allclose(u[full], expected, rtol=1e-12)
    assert np.max(np.abs(u)) < np.max(np.abs(ideal.voltage_applied_v)) == 15.0


def test_the_charge_drawn_lowers_the_open_circuit_voltage() -> None:
    """A sloped battery of tiny capacity: as the charge runs down the full-duty voltage falls
    (the flat one at the same resistance stays where it is)."""
    sloped = BatteryConfig(15.0, empty_v=10.0, internal_resistance_ohm=0.1, capacity_ah=1e-4)
    flat = replace(sloped, empty_v=None)
    runs = _runs(*(replace(PUSHED, loop=replace(PUSHED.loop, battery=b)) for b in (sloped, flat)))
    late = [np.max(np.abs(r.voltage_applied_v[200:260])) for r in runs]
    assert late[0] < late[1]


def test_energy_is_the_integral_of_u_i() -> None:
    runs = _runs(PUSHED, replace(PUSHED, supply_v=None, theta0_deg=2.0))
    params = BikeParameters()
    ak = params.a * motor_constant(params)
    for run in runs:
        u, w, t = run.voltage_applied_v, run.wheel_speed_rad_s, run.time_s
        i_start = (u[:-1] - ak * w[:-1]) / params.R  # the held voltage's current at each end
        i_end = (u[:-1] - ak * w[1:]) / params.R
        times = np.ravel(np.column_stack([t[:-1], t[1:]]))
        power = np.ravel(np.column_stack([u[:-1] * i_start, u[:-1] * i_end]))
        energy = sum(
            np.trapezoid(power[j : j + 2], times[j : j + 2]) for j in range(0, times.size, 2)
        )
        assert run.energy_j == pytest.approx(energy, rel=1e-9)
        assert run.mean_power_w == pytest.approx(energy / t[-1], rel=1e-9)
        peak = max(np.max(np.abs(run.current_a)), np.max(np.abs(i_end)))
        assert run.peak_current_a == peak
        assert run.peak_current_a >= np.max(np.abs(run.current_a))
        summary = run.summary()
        assert summary["mean_power_w"] == run.mean_power_w
        assert summary["peak_current_a"] == run.peak_current_a


def test_battery_keys_are_checked() -> None:
    with pytest.raises(InputError, match=r"battery\.empty_v"):
        BatteryConfig(ocv_v=12.0, empty_v=13.0)
    with pytest.raises(InputError, match=r"battery\.soc"):
        BatteryConfig(soc=1.5)
    with pytest.raises(InputError, match=r"simulation\.supply_v"):
        SimConfig(supply_v=12.0, loop=replace(SimConfig().loop, battery=BatteryConfig(15.0)))
    assert BatteryConfig(16.8, 12.0).open_circuit_v(0.5) == pytest.approx(14.4)
    assert math.isclose(BatteryConfig(16.8).open_circuit_v(0.1), 16.8)
