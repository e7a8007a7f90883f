"""The log format, the simulator's own log, the excitation and the flywheel friction."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.ident.fit import check_log_for_fit
from sbtwb_sim.ident.logfile import read_log, write_log
from sbtwb_sim.ident.simlog import mujoco_readings, run_log
from sbtwb_sim.loop import simulate
from sbtwb_sim.physics.hinge import HingeModel
from sbtwb_sim.plant import BikeParameters, load_parameters
from sbtwb_sim.sensors import ComplementaryImu
from sbtwb_sim.sim.excitation import Excitation
from sbtwb_sim.sim.scenario import load_scenario

HEAD = "# encoder_ppr = 100\n# imu_height_m = 0.05\n"
COLS = "time [s],voltage [V],gyro_x [rad/s],accel_y [m/s^2],accel_z [m/s^2],encoder [count]\n"


def _rows(n: int = 5, t=None) -> str:
    t = np.arange(n) * 1e-3 if t is None else t
    return "".join(f"{float(x)!r},1.0,0.0,0.0,9.8,{i}\n" for i, x in enumerate(t))


@pytest.fixture(scope="module")
def short_run():
    """A 0.3 s run of the sensor_noise scenario (IMU, encoder) and its configuration."""
    scenario = load_scenario("sensor_noise")
    config = dataclasses.replace(scenario.config, duration_s=0.3, settle_hold_s=0.1)
    system = controllers.load_spec("paper_r15").system
    return simulate(config, system, name="r15", params=scenario.params), config


def test_logged_readings_are_the_ones_the_filter_saw(short_run):
    # The complementary filter (sensors.py's equation, written out here) over the logged raw
    # readings reproduces the tilt the run's controller saw, bit for bit.
    result, config = short_run
    log = run_log(result, config, None)
    imu = ComplementaryImu(config.loop.sensor, 1e-3, result.time_s.size, result.seed)
    _, ay0, az0 = mujoco_readings(result, config, None)
    est = imu.initial_estimate(ay0[0], az0[0])
    out = np.empty(result.time_s.size)
    for k in range(out.size):
        theta_acc = math.atan2(-log.accel_y_m_s2[k], log.accel_z_m_s2[k])
        est = imu.alpha * (est + 1e-3 * -log.gyro_x_rad_s[k]) + (1 - imu.alpha) * theta_acc
        out[k] = est
    assert np.array_equal(out, result.tilt_measured_rad)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_log_round_trip(short_run, tmp_path, suffix):
    result, config = short_run
    log = run_log(result, config, None)
    back = read_log(write_log(log, tmp_path / f"run{suffix}"))
    for name, column in log.columns().items():
        assert np.array_equal(column, back.columns()[name]), name
    assert (back.encoder_ppr, back.imu_height_m) == (100, 0.05)


BAD = {
    "missing column": (HEAD + COLS.replace(",encoder [count]", ""), "encoder"),
    "wrong unit": (HEAD + COLS.replace("gyro_x [rad/s]", "gyro_x [deg/s]"), "gyro_x"),
    "nan": (HEAD + COLS + _rows(3) + "0.003,nan,0.0,0.0,9.8,3\n", "voltage (row 7)"),
    "duplicated time": (HEAD + COLS + _rows(3, [0.0, 0.001, 0.001]), "time (row 6)"),
    "time backwards": (HEAD + COLS + _rows(3, [0.0, 0.002, 0.001]), "time (row 6)"),
    "empty": ("", "row 1"),
    "no metadata": (COLS + _rows(3), "encoder_ppr"),
    "not a number": (HEAD + COLS + _rows(2) + "0.002,x,0,0,9.8,2\n", "voltage (row 6)"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_logs_name_file_column_row(tmp_path, case):
    text, where = BAD[case]
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_log(path)
    line = str(info.value)
    assert str(path) in line and where in line and "\n" not in line


def test_log_shorter_than_a_window(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text(HEAD + COLS + _rows(100))
    with pytest.raises(InputError, match=r"time \(row 103\).*shorter than one window"):
        check_log_for_fit(read_log(path), 0.3)


def test_cli_bad_log_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(HEAD + COLS.replace("gyro_x [rad/s]", "gyro_x [deg/s]") + _rows(3))
    code = main(["identify", str(path), "--out", str(tmp_path / "p.toml")])
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert (
        len(lines) == 1 and str(path) in lines[0] and "gyro_x" in lines[0] and "row 3" in lines[0]
    )


def test_zero_friction_leaves_the_model_unchanged():
    explicit = BikeParameters(b_v=0.0, tau_c=0.0)
    a, _ = HingeModel().build([BikeParameters()], [15.0])
    b, _ = HingeModel().build([explicit], [15.0])
    for name in ("dof_damping", "dof_frictionloss", "body_mass", "body_inertia", "actuator_gear"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.opt.disableflags == b.opt.disableflags
    assert "b_v" not in BikeParameters().to_dict()


def test_friction_torques_are_viscous_and_coulomb():
    # A spinning flywheel, no voltage: the joint's passive and friction-loss forces are
    # -b_v phi_dot and -tau_c sign(phi_dot) (the definition of the two friction laws).
    bike = BikeParameters(b_v=2e-3, tau_c=0.03)
    model, (ix,) = HingeModel().build([bike], [None])
    data = mujoco.MjData(model)
    for speed in (-40.0, 25.0):
        data.qvel[ix.wheel_dof] = speed
        mujoco.mj_forward(model, data)
        assert data.qfrc_passive[ix.wheel_dof] == pytest.approx(-2e-3 * speed)
        assert data.qfrc_constraint[ix.wheel_dof] == pytest.approx(-0.03 * np.sign(speed), rel=1e-3)


def test_friction_parameters_load(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[bike]\nb_v = 0.001\ntau_c = 0.04\n")
    assert load_parameters(path).tau_c == 0.04
    path.write_text("[bike]\ntau_c = -0.1\n")
    with pytest.raises(InputError, match="tau_c"):
        load_parameters(path)


def test_excitation_signals():
    ex = Excitation(prbs_v=2.0, prbs_hold_s=0.02, lean_deg=2.0, lean_period_s=10.0, start_s=1.0)
    prbs, lean = ex.signals(1e-3, 30001)
    assert np.all(prbs[:1000] == 0) and set(np.unique(prbs[1000:])) == {-2.0, 2.0}
    changes = np.flatnonzero(np.diff(prbs[1000:])) + 1
    assert np.all(changes % 20 == 0)  # held 20 samples
    assert lean[1000] == pytest.approx(math.radians(2.0)) and lean[6500] < 0
    assert lean[11000] > 0


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["run", "sensor_noise", "--log-csv", "X"], "logs a single run"),
        (["run", "push", "--controller", "paper_r15", "--log-csv", "X"], "pushes"),
        (["run", "sensor_noise", "--params", "/nonexistent.toml"], "nonexistent.toml"),
    ],
)
def test_run_log_and_params_errors_exit_2(tmp_path, capsys, args, says):
    args = [str(tmp_path / "x.csv") if a == "X" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]


def test_run_params_replaces_the_scenario_bicycle(tmp_path):
    from sbtwb_sim.sim.override import with_params_file

    path = tmp_path / "bike.toml"
    path.write_text("[bike]\nm1 = 12.0\ncurrent_limit_a = 20.0\n")
    scenario = with_params_file(load_scenario("sensor_noise"), path)
    assert scenario.params.m1 == 12.0
    assert scenario.config.loop.current_limit_a == 20.0
