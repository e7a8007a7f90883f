"""``sbtwb export``: the C code compiles, runs the loop's controller, and fails cleanly.

Every numerical test compiles the exported files with the system C compiler ``cc`` (C99,
``-Wall -Wextra -pedantic -Werror``) into a shared library and drives it through ctypes. Where no
``cc`` exists these tests are skipped (and say so); the export itself is still tested.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.discrete import ControllerImplementation, DiscreteController, LoopController
from sbtwb_sim.export import CompiledController, c_source, compiler, identifier, realize
from sbtwb_sim.export.build import CFLAGS
from sbtwb_sim.loop import simulate
from sbtwb_sim.sim.scenario import load_scenario

needs_cc = pytest.mark.skipif(
    compiler() is None, reason="no C compiler (cc) on this machine: the C export is not compiled"
)
STRICT = (*CFLAGS, "-Werror")
PAPER = ("paper_r15", "paper_dpp5", "paper_dpp4")


def _export(tmp: Path, name: str, form: str = "ss", precision: str = "float64") -> Path:
    """Write the export of a controller (1 kHz) and return the path of IDENT.c."""
    r = realize(controllers.load(name), 1000.0, form)
    src = c_source(r, name, precision=precision)
    out = tmp / f"{name}_{form}_{precision}"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{src.ident}.h").write_text(src.header, encoding="utf-8")
    (out / f"{src.ident}.c").write_text(src.source, encoding="utf-8")
    return out / f"{src.ident}.c"


@pytest.fixture(scope="module")
def recorded_error() -> np.ndarray:
    """10 s of a recorded error signal: e = w - theta (true tilt) of a closed-loop MuJoCo run.

    The IMU scenario (noise, bias, complementary filter, 15 V) with DPP4, 10 s at 1 kHz. The true
    tilt, not the measured one DPP4 saw: replaying its own input through the loop's own
    arithmetic would reproduce the closed loop bit for bit, and any other arithmetic (C, dlsim)
    would then be compared with a run in which rounding never excites the unstable mode.
    """
    scenario = load_scenario("sensor_noise")
    config = replace(scenario.config, duration_s=10.0)
    run = simulate(config, controllers.load("paper_dpp4"), name="dpp4", params=scenario.params)
    assert run.time_s.size == 10001
    return -run.tilt_rad


def _running_relative(a: np.ndarray, ref: np.ndarray) -> float:
    """max_k |a_k - ref_k| / max_{j<=k} |ref_j|: each sample relative to the signal so far.

    The open-loop controllers are unstable (the pole at +10.3 rad/s, a double pole at 0), so a
    replay grows without bound; relative to the running maximum every sample counts, not only
    the exponential tail.
    """
    scale = np.maximum.accumulate(np.abs(ref))
    scale[scale == 0.0] = 1.0
    return float(np.max(np.abs(a - ref) / scale))


# --- names and files --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "ident"),
    [
        ("paper_dpp4", "paper_dpp4"),
        ("my-ctrl v2.1", "my_ctrl_v2_1"),
        ("4th", "c_4th"),
        ("_x", "c__x"),
        ("a/b", "a_b"),
    ],
)
def test_identifier_replaces_non_identifier_characters(name: str, ident: str) -> None:
    assert identifier(name) == ident
    assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", identifier(name))


def test_cli_writes_header_and_source_0644(tmp_path: Path, capsys) -> None:
    old = os.umask(0o022)
    try:
        code = main(["export", "paper_dpp4", "--rate", "1000", "--out", str(tmp_path), "--json"])
    finally:
        os.umask(old)
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["ident"] == "paper_dpp4" and record["n_inputs"] == 1
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["paper_dpp4.c", "paper_dpp4.h"]  # no temporary files left
    for p in tmp_path.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o644
    header = (tmp_path / "paper_dpp4.h").read_text()
    for macro in ("paper_dpp4_N_INPUTS 1", "paper_dpp4_RATE_HZ 1000.0", "paper_dpp4_SUPPLY_V 15.0"):
        assert f"#define {macro}" in header
    assert "typedef struct" in header and "} paper_dpp4_state;" in header
    assert "float paper_dpp4_step(paper_dpp4_state *s, const float *measurements);" in header
    assert "void paper_dpp4_reset(paper_dpp4_state *s);" in header
    source = (tmp_path / "paper_dpp4.c").read_text()
    includes = re.findall(r"#include\s+(\S+)", source + header)
    assert includes == ["<math.h>", '"paper_dpp4.h"']
    for word in ("malloc", "calloc", "realloc", "free("):
        assert word not in source
    assert "static const float paper_dpp4_A[4][4]" in source


def test_sos_table_is_in_cmsis_order(tmp_path: Path) -> None:
    """b0, b1, b2, -a1, -a2 per stage: the stages multiply to the discrete transfer function."""
    r = realize(controllers.load("paper_dpp4"), 1000.0, "sos")
    src = c_source(r, "paper_dpp4", precision="float64")
    body = src.source.split("paper_dpp4_SOS[")[1].split("};")[0].split("=")[1]
    table = np.array([float(x) for x in body.strip(" {}\n").replace("\n", " ").split(",")])
    table = table.reshape(-1, 5)
    # frequency response of the CMSIS stages y = b0 x + b1 x1 + b2 x2 + a1' y1 + a2' y2
    z = np.exp(1j * np.linspace(0.01, 3.0, 7))
    h = np.ones_like(z)
    for b0, b1, b2, na1, na2 in table:
        h *= (b0 + b1 / z + b2 / z**2) / (1 - na1 / z - na2 / z**2)
    dc = r.discrete
    ref = [(dc.C @ np.linalg.solve(zk * np.eye(dc.order) - dc.A, dc.B) + dc.D)[0, 0] for zk in z]
    np.testing.assert_allclose(h, ref, rtol=1e-8)


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["nope", "--rate", "1000"], "CONTROLLER = 'nope'"),
        (["paper_dpp4", "--rate", "0"], "--rate = 0.0"),
        (["paper_dpp4", "--rate", "-5"], "--rate = -5.0"),
        (["paper_dpp4", "--rate", "nan"], "--rate = nan"),
        (["paper_dpp4", "--rate", "inf"], "--rate = inf"),
        (["paper_dpp4", "--rate", "1000", "--supply-v", "0"], "--supply-v = 0.0"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    argv: list[str], needle: str, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "out"
    assert main(["export", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists() or not any(out.iterdir())


def test_unwritable_out_dir_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["export", "paper_dpp4", "--rate", "1000", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err and str(blocker) in err
    assert "is a file" in err or "cannot write" in err  # the wording is fileio's


# --- the compiled code ------------------------------------------------------------------------


@needs_cc
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("form", ["ss", "sos"])
def test_export_compiles_cleanly_and_reads_its_header(form: str, precision: str, tmp_path) -> None:
    c = CompiledController(_export(tmp_path, "paper_r15", form, precision), flags=STRICT)
    assert c.precision == precision and c.n_inputs == 1 and c.inputs == ("tilt_error",)
    assert c.rate_hz == 1000.0 and c.supply_v == 15.0
    assert c.discretization == "tustin" and c.anti_windup == "conditioning"
    assert c.order == (15 if form == "ss" else 16)  # 8 stages (one first-order) x 2 words
    assert isinstance(c, ControllerImplementation)  # the loop's implementation seam


@needs_cc
@pytest.mark.parametrize("name", PAPER)
def test_float64_ss_equals_the_python_controller_on_a_recorded_error(
    name: str, recorded_error: np.ndarray, tmp_path: Path
) -> None:
    """Without bounds: C == DiscreteController.step == scipy.signal.dlsim within 1e-12."""
    c = CompiledController(_export(tmp_path, name), flags=STRICT)
    applied, command = c.run(recorded_error)
    assert np.array_equal(applied, command)  # unbounded: nothing clamped
    dc = realize(controllers.load(name), 1000.0).discrete
    dc.reset()
    python = np.array([dc.step(e) for e in recorded_error.tolist()])
    _, y, _ = scipy.signal.dlsim((dc.A, dc.B, dc.C, dc.D, dc.dt), recorded_error)
    assert _running_relative(applied, python) <= 1e-12
    assert _running_relative(applied, y[:, 0]) <= 1e-12
    assert _running_relative(python, y[:, 0]) <= 1e-12


@needs_cc
@pytest.mark.parametrize("name", PAPER)
def test_float64_sos_equals_scipy_sosfilt(name: str, recorded_error: np.ndarray, tmp_path) -> None:
    """The cascade against scipy's own DF2T cascade (same sections) and against the ss system.

    Over the first second: after that the open-loop replay of an unstable controller is
    dominated by its unstable mode, excited by rounding, which differs between realisations.
    """
    c = CompiledController(_export(tmp_path, name, "sos"), flags=STRICT)
    e = recorded_error[:1001]
    applied, _ = c.run(e)
    r = realize(controllers.load(name), 1000.0, "sos")
    assert _running_relative(applied, scipy.signal.sosfilt(r.sos, e)) <= 1e-12
    dc = r.discrete
    _, y, _ = scipy.signal.dlsim((dc.A, dc.B, dc.C, dc.D, dc.dt), e)
    # the sections come from computed poles and zeros: the same system to about 1e-9
    assert _running_relative(applied, y[:, 0]) <= 1e-8


class _Conditioned:
    """The loop's conditioning written out independently: e_eff = (u_a - C x) / D."""

    def __init__(self, dc: DiscreteController) -> None:
        self.dc = dc

    def run(self, e: np.ndarray, lo: float, hi: float) -> np.ndarray:
        A, B, C, D = self.dc.A, self.dc.B[:, 0], self.dc.C[0], self.dc.D[0, 0]
        x = np.zeros(self.dc.order)
        out = np.empty(len(e))
        for k, ek in enumerate(e.tolist()):
            cx = float(C @ x)
            u = cx + D * ek
            ua = min(max(u, lo), hi)
            if ua != u:
                ek = (ua - cx) / D
            x = A @ x + B * ek
            out[k] = ua
        return out


@needs_cc
@pytest.mark.parametrize("form", ["ss", "sos"])
@pytest.mark.parametrize("name", PAPER)
def test_clamped_step_has_the_conditioning_anti_windup(
    name: str, form: str, recorded_error: np.ndarray, tmp_path: Path
) -> None:
    """At +-15 V the C state follows e_eff; IDENT_step is IDENT_step_bounded at +-supply.

    The replay saturates most of the time; where it leaves saturation, differences in the order
    of the additions shift the switching instants slightly, so the bound is 1e-9 of the supply
    for the same matrices (ss) and 1e-5 for the cascade, a different realisation whose
    coefficients agree with the matrices' transfer function to about 1e-9.
    """
    c = CompiledController(_export(tmp_path, name, form), flags=STRICT)
    e = recorded_error
    applied, command = c.run(e, -15.0, 15.0)
    assert np.all(np.abs(applied) <= 15.0)
    assert np.array_equal(applied, np.clip(command, -15.0, 15.0))
    assert np.mean(np.abs(command) > 15.0) > 0.1  # the clamp did act
    dc = realize(controllers.load(name), 1000.0).discrete
    loop = LoopController(dc, "conditioning")  # the loop's own implementation
    loop.reset()
    ref = np.array([loop.step((x,), -15.0, 15.0)[1] for x in e.tolist()])
    assert np.max(np.abs(applied - ref)) <= (1e-9 if form == "ss" else 1e-5) * 15.0
    # and the loop's gain form is the e_eff formula
    assert np.max(np.abs(_Conditioned(dc).run(e, -15.0, 15.0) - ref)) <= 1e-9 * 15.0
    c.reset()
    via_step = np.array([c.step_supply(x) for x in e[:2000].tolist()])
    np.testing.assert_array_equal(via_step, applied[:2000])


@needs_cc
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("form", ["ss", "sos"])
def test_the_object_file_calls_nothing_outside_itself(form: str, precision: str, tmp_path) -> None:
    """No malloc, no libm, no libc: the object has no undefined symbols (``nm -u``)."""
    if shutil.which("nm") is None:
        pytest.skip("no nm on this machine")
    c_path = _export(tmp_path, "paper_r15", form, precision)
    obj = tmp_path / "r15.o"
    subprocess.run([compiler(), *STRICT, "-c", str(c_path), "-o", str(obj)], check=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True).stdout
    assert undefined.strip() == ""
    defined = subprocess.run(["nm", "-g", str(obj)], capture_output=True, text=True).stdout
    names = sorted(line.split()[-1] for line in defined.splitlines())
    assert names == ["paper_r15_reset", "paper_r15_step", "paper_r15_step_bounded"]


@needs_cc
def test_a_source_that_does_not_compile_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "broken.h").write_text("#define broken_N_INPUTS 1\n")
    (tmp_path / "broken.c").write_text("int broken_step( {\n")
    with pytest.raises(Exception) as info:
        CompiledController(tmp_path / "broken.c")
    text = str(info.value)
    assert "does not compile" in text and "broken.c" in text and "\n" not in text


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_sections_of_a_strictly_proper_discrete_controller_keep_its_delay(
    method: str, tmp_path: Path
) -> None:
    """ZOH of 10/(s+10) is b z^-1 / (1 - a z^-1): no zero at z = 0 may be invented."""
    path = tmp_path / "lag.toml"
    path.write_text('name = "lag"\n[transfer_function]\nnum = [10.0]\nden = [1.0, 10.0]\n')
    r = realize(controllers.load(path), 1000.0, "sos", method, "none")
    dc = r.discrete
    e = np.cos(np.arange(200) * 0.1)
    _, y, _ = scipy.signal.dlsim((dc.A, dc.B, dc.C, dc.D, dc.dt), e)
    np.testing.assert_allclose(scipy.signal.sosfilt(r.sos, e), y[:, 0], rtol=1e-12, atol=1e-15)
    if method == "zoh":
        a = 1.0 - np.exp(-10.0 * 1e-3)  # the exact ZOH step response after one sample
        assert scipy.signal.sosfilt(r.sos, np.ones(2))[1] == pytest.approx(a, rel=1e-12)
        assert scipy.signal.sosfilt(r.sos, np.ones(2))[0] == 0.0


def test_without_feed_through_conditioning_falls_back_as_in_the_loop(
    tmp_path: Path, capsys
) -> None:
    """The loop's rule: D = 0 has no conditioning; the state space takes back-calculation,
    the cascade (which has no state coordinates for it) refuses."""
    path = tmp_path / "lag.toml"
    path.write_text('name = "lag"\n[transfer_function]\nnum = [10.0]\nden = [1.0, 10.0]\n')
    argv = ["export", str(path), "--rate", "1000", "--discretization", "zoh", "--json"]
    assert main([*argv, "--out", str(tmp_path / "ss")]) == 0
    assert json.loads(capsys.readouterr().out)["anti_windup"] == "back_calculation"
    assert main([*argv, "--form", "sos", "--out", str(tmp_path / "sos")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--anti-windup" in err
    out = ["--form", "sos", "--anti-windup", "none", "--out", str(tmp_path / "sos")]
    assert main([*argv, *out]) == 0


# --- the MuJoCo loop through the compiled controller ------------------------------------------


@needs_cc
@pytest.mark.parametrize("form", ["ss", "sos"])
@pytest.mark.parametrize("name", PAPER)
def test_mujoco_loop_through_the_float64_c_controller_equals_the_python_run(
    name: str, form: str, tmp_path: Path
) -> None:
    """1 deg at 15 V (the supply clamps, conditioning acts): same outcome, theta within 1e-9."""
    scenario = load_scenario("initial_tilt_15v")
    python = simulate(scenario.config, controllers.load(name), name=name, params=scenario.params)
    impl = CompiledController(_export(tmp_path, name, form))
    c = simulate(scenario.config, None, name=name, params=scenario.params, implementation=impl)
    assert c.outcome == python.outcome
    assert c.time_s.size == python.time_s.size
    assert np.max(np.abs(c.tilt_rad - python.tilt_rad)) <= 1e-9
    assert c.saturated_fraction == python.saturated_fraction > 0.0


@needs_cc
def test_run_controller_c_closes_the_loop_through_the_cli(tmp_path: Path, capsys) -> None:
    out = tmp_path / "c"
    argv = ["export", "paper_dpp4", "--rate", "1000", "--precision", "float64", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    args = ["run", "initial_tilt_15v", "--json", "--controller", "paper_dpp4"]
    assert main([*args, "--controller-c", str(out / "paper_dpp4.c")]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    assert [r["controller"] for r in runs] == ["paper_dpp4", "paper_dpp4 (C)"]
    python, c = runs
    assert c["outcome"] == python["outcome"]
    for key in ("max_abs_tilt_deg", "max_abs_voltage_v", "saturated_fraction", "energy_j"):
        assert c[key] == pytest.approx(python[key], rel=1e-9, abs=1e-12), key


@needs_cc
def test_run_controller_c_bad_input_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    good = tmp_path / "good"
    assert main(["export", "paper_dpp4", "--rate", "500", "--out", str(good)]) == 0
    (tmp_path / "bad.h").write_text((good / "paper_dpp4.h").read_text())
    (tmp_path / "bad.c").write_text("this is not C\n")
    capsys.readouterr()
    for path, needle in (
        (tmp_path / "missing.c", "must be an existing IDENT.c file"),
        (tmp_path / "bad.c", "does not compile"),
        (good / "paper_dpp4.c", "loop rate"),  # exported at 500 Hz, the scenario runs 1 kHz
    ):
        assert main(["run", "initial_tilt_15v", "--controller-c", str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and str(path) in err[0], err


MIMO = """\
name = "pd-lag"
inputs = ["tilt", "tilt_rate"]
[state_space]
A = [[-20.0]]
B = [[20.0, 0.0]]
C = [[-300.0]]
D = [[-900.0, -40.0]]
"""


@needs_cc
@pytest.mark.parametrize("scheme", ["none", "conditioning", "back_calculation"])
def test_multi_input_state_space_equals_the_loop_controller(scheme: str, tmp_path: Path) -> None:
    """Two measurements in the file's inputs order; the loop's three anti-windup schemes."""
    path = tmp_path / "pd.toml"
    path.write_text(MIMO)
    r = realize(controllers.load(path), 1000.0, "ss", "tustin", scheme)
    assert r.inputs == ("tilt", "tilt_rate")
    src = c_source(r, "pd-lag", precision="float64")
    (tmp_path / "pd_lag.h").write_text(src.header)
    (tmp_path / "pd_lag.c").write_text(src.source)
    c = CompiledController(tmp_path / "pd_lag.c", flags=STRICT)
    assert c.inputs == ("tilt", "tilt_rate") and c.n_inputs == 2 and c.anti_windup == scheme
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(0, 0.002, (3000, 2)), axis=0)
    loop = LoopController(r.discrete, scheme)
    loop.reset()
    ref = np.array([loop.step(tuple(row), -5.0, 5.0) for row in y.tolist()])
    applied, command = c.run(y, -5.0, 5.0)
    assert np.mean(np.abs(command) > 5.0) > 0.05  # the clamp acts
    np.testing.assert_allclose(command, ref[:, 0], rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    np.testing.assert_allclose(applied, ref[:, 1], rtol=0, atol=1e-9 * 5.0)


def test_a_biquad_cascade_refuses_two_inputs(tmp_path: Path, capsys) -> None:
    path = tmp_path / "pd.toml"
    path.write_text(MIMO)
    argv = ["export", str(path), "--rate", "1000", "--form", "sos", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--form" in err and "2" in err


@needs_cc
def test_current_limited_bounds_reach_step_bounded(tmp_path: Path) -> None:
    """The driver's current window moves the bounds every sample: C and Python agree."""
    scenario = load_scenario("current_limit_20a")
    name = "paper_dpp4"
    python = simulate(scenario.config, controllers.load(name), name=name, params=scenario.params)
    impl = CompiledController(_export(tmp_path, name))
    c = simulate(scenario.config, None, name=name, params=scenario.params, implementation=impl)
    assert c.outcome == python.outcome
    assert np.max(np.abs(c.tilt_rad - python.tilt_rad)) <= 1e-9
    assert np.max(np.abs(c.voltage_applied_v - python.voltage_applied_v)) <= 1e-9 * 15.0
    # the window did bind, far inside the supply: the bounds came from the driver
    assert np.max(np.abs(python.current_a)) == pytest.approx(20.0, rel=1e-9)
    assert np.max(np.abs(python.voltage_applied_v)) < 15.0
