"""Faults (``[[faults]]``): every kind is recorded as an event and does what physics says.

The expected behaviour comes from the fault's definition, not from an earlier run: a fault of
no duration (or a sag to the supply itself) changes nothing bit for bit; a fault on a signal a
controller does not read changes nothing; a held reading is the reading before the hold; the
first sample a signal fault touches moves the command by the discrete controller's feedthrough
``D`` times the signal's change (python-control's own Tustin discretisation); a supply sag
bounds the applied voltage; a burst of missed samples from t = 0 leaves the controller running
on a constant reading, whose commands are python-control's forced response to that constant.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.sim.config import FAULT_KINDS, Fault, SimConfig
from sbtwb_sim.sim.scenario import load_scenario

SHORT = 0.25  # [s] every run here is short
KINDS = FAULT_KINDS  # every kind the scenario format accepts has its shipped scenario


def _run(config: SimConfig, name: str = "designed_lqg"):
    return simulate(config, controllers.load(name), name=name)


def _base(**kw) -> SimConfig:
    values = {"duration_s": SHORT, "theta0_deg": 0.5, "seed": 3, "settle_hold_s": 0.0} | kw
    return SimConfig(**values)


def _same(a, b) -> None:
    for field in ("tilt_rad", "voltage_cmd_v", "voltage_applied_v", "tilt_measured_rad"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def _discrete_d(name: str, signal: str) -> float:
    """The Tustin-discretised controller's feedthrough from ``signal`` [V per unit]."""
    system = controllers.load(name)
    discrete = control.sample_system(system, 0.001, method="tustin")
    labels = list(system.input_labels)
    return float(np.asarray(discrete.D)[0, labels.index(signal)])


@pytest.mark.parametrize("scenario", [f"fault_{k}" for k in KINDS])
def test_shipped_fault_scenarios_parse_and_name_their_kind(scenario: str) -> None:
    config = load_scenario(scenario).config
    assert [f.kind for f in config.faults] == [scenario.removeprefix("fault_")]


NOTHING = (
    Fault("imu_dropout", 0.1, 0.0),
    Fault("encoder_stuck", 0.1, 0.0),
    Fault("gyro_spike", 0.1, 0.0, rate_rad_s=5.0),
    Fault("missed_samples", 0.1, 0.0),
    Fault("supply_sag", 0.0, SHORT, supply_v=15.0),
    Fault("encoder_glitch", 0.1, counts=0),
)


@pytest.mark.parametrize("sensor", ["ideal", "imu"])
def test_a_fault_of_nothing_changes_nothing_bit_for_bit(sensor: str) -> None:
    """A dropout, a stuck encoder, a spike, a burst of 0 s, a glitch of 0 counts, a sag to the
    supply itself: one batch (a run is the same bit for bit in a batch of any size)."""
    base = _base(sensor=replace(_base().loop.sensor, model=sensor))
    configs = [base] + [replace(base, faults=(f,)) for f in NOTHING]
    plain, *faulty = simulate_batch(configs, controllers.load("designed_lqg"), name="lqg")
    for fault, run in zip(NOTHING, faulty, strict=True):
        _same(plain, run)
        assert fault.kind in [e.kind for e in run.events]
    assert not set(KINDS) & {e.kind for e in plain.events}


def test_encoder_faults_leave_a_tilt_only_controller_alone() -> None:
    config = _base(sensor=replace(_base().loop.sensor, model="imu"))
    faults = (Fault("encoder_stuck", 0.1, 0.2), Fault("encoder_glitch", 0.1, counts=30))
    configs = [config] + [replace(config, faults=(f,)) for f in faults]
    plain, *faulty = simulate_batch(configs, controllers.load("paper_dpp4"), name="dpp4")
    for run in faulty:
        _same(plain, run)


def test_imu_dropout_holds_the_ideal_reading() -> None:
    fault = Fault("imu_dropout", 0.1, 0.05)
    run = _run(_base(faults=(fault,)), "paper_dpp4")
    k0, k1 = 100, 150
    held = run.tilt_measured_rad[k0:k1]
    assert np.all(held == run.tilt_rad[k0 - 1])
    assert run.tilt_measured_rad[k1] == run.tilt_rad[k1]
    assert np.any(run.tilt_rad[k0:k1] != run.tilt_rad[k0 - 1])  # the bike moved meanwhile
    event = next(e for e in run.events if e.kind == "imu_dropout")
    assert event.time_s == pytest.approx(0.1) and event.data["samples"] == 50


@pytest.mark.parametrize(
    ("fault", "signal", "change"),
    [
        (Fault("gyro_spike", 0.1, 0.01, rate_rad_s=0.5), "tilt_rate", 0.5),
        (Fault("encoder_glitch", 0.1, counts=3), "wheel_speed", 3 * 2 * math.pi / (100 * 0.001)),
    ],
    ids=["gyro_spike", "encoder_glitch"],
)
def test_a_signal_fault_moves_the_command_by_the_feedthrough(
    fault: Fault, signal: str, change: float
) -> None:
    base = _base(supply_v=None)
    plain, faulty = _run(base), _run(replace(base, faults=(fault,)))
    k = 100
    np.testing.assert_array_equal(plain.voltage_cmd_v[:k], faulty.voltage_cmd_v[:k])
    expected = _discrete_d("designed_lqg", signal) * change
    step = faulty.voltage_cmd_v[k] - plain.voltage_cmd_v[k]
    assert step == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_stuck_encoder_with_the_ideal_sensor_reads_no_speed() -> None:
    """Stuck over the whole run, designed_lqg is the controller without its speed input."""
    base = _base(supply_v=None)
    stuck = _run(replace(base, faults=(Fault("encoder_stuck", 0.0, SHORT + 1.0),)))
    system = controllers.load("designed_lqg")
    column = list(system.input_labels).index("wheel_speed")
    B, D = np.array(system.B), np.array(system.D)
    B[:, column] = 0.0
    D[:, column] = 0.0
    blind = control.ss(system.A, B, system.C, D, inputs=system.input_labels, outputs=["voltage"])
    reference = simulate(base, blind, name="blind")
    np.testing.assert_allclose(stuck.voltage_cmd_v, reference.voltage_cmd_v, rtol=0, atol=1e-12)


def test_supply_sag_bounds_the_applied_voltage() -> None:
    fault = Fault("supply_sag", 0.0, 0.1, supply_v=4.0)
    run = _run(_base(theta0_deg=1.0, faults=(fault,)), "paper_dpp4")
    assert np.max(np.abs(run.voltage_applied_v[:100])) == 4.0
    assert np.max(np.abs(run.voltage_applied_v[100:])) > 4.0
    event = next(e for e in run.events if e.kind == "supply_sag")
    assert event.data["supply_v"] == 4.0


def test_missed_samples_from_the_start_run_on_the_first_reading() -> None:
    theta0 = 0.5
    base = SimConfig(duration_s=0.05, theta0_deg=theta0, supply_v=None, settle_hold_s=0.0)
    run = _run(replace(base, faults=(Fault("missed_samples", 0.0, 1.0),)), "paper_dpp4")
    discrete = control.sample_system(controllers.load("paper_dpp4"), 0.001, method="tustin")
    n = run.time_s.size
    e = np.full(n, -math.radians(theta0))  # the tilt error of the first reading, held
    expected = control.forced_response(discrete, np.arange(n) * 0.001, e).outputs
    np.testing.assert_allclose(run.voltage_cmd_v, np.ravel(expected), rtol=1e-9, atol=1e-9)


def test_fault_keys_are_checked() -> None:
    with pytest.raises(InputError, match=r"faults\.0\.supply_v"):
        SimConfig(faults=(Fault("supply_sag", 0.0, 1.0),))
    with pytest.raises(InputError, match=r"faults\.0\.kind"):
        SimConfig(faults=(Fault("meteor", 0.0, 1.0),))
    with pytest.raises(InputError, match=r"faults\.0\.start_s"):
        SimConfig(duration_s=1.0, faults=(Fault("imu_dropout", 2.0, 1.0),))
