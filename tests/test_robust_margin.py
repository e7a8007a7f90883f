"""The robust margin of ``sbtwb design`` against an independent linear eigenvalue check.

The check here has its own linearisation of the bicycle (eq. (5) written again from the
Lagrangian, below), its own payload model (a point mass m at height h adds m h^2 to the inertia
about the contact line and m h to the gravity moment), its own corners and its own closed loop;
it shares with the library only the parameter values and the controller file. The review's
figures for designed_hinf_dpp with 5 kg at 0.3 m (damping ratio 0.030, poles -0.088 +- 2.897j,
stability lost at 5.24 kg) are the second, external source.
"""

from __future__ import annotations

import itertools
import textwrap

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.design import uncertainty_set
from sbtwb_sim.design.robust import robust_margin
from sbtwb_sim.design.spec import load_spec
from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import BikeParameters

TABLE_I = BikeParameters()
CORNERS = {"m1": 0.3, "h1": 0.2, "I1": 0.3}  # the design specs' robustness corners
HEIGHT = 0.3  # [m]


def _plant(p: dict[str, float], mass: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (5) from the Lagrangian: states (theta, theta_dot, phi_dot), input U [V].

    Kinetic energy 1/2 J0 theta_dot^2 + 1/2 I2 (theta_dot + phi_dot)^2, J0 the frame's (and
    payload's) inertia about the contact line; potential energy B g cos(theta); the motor's torque
    tau = a Km (U - a Ke phi_dot) / R acts on the flywheel and, reversed, on the frame. Linearised:
    J0 theta_ddot = B g theta - tau, I2 (theta_ddot + phi_ddot) = tau.
    """
    j0 = p["m1"] * p["h1"] ** 2 + p["m2"] * p["h2"] ** 2 + p["I1"] + mass * height**2
    b = p["m1"] * p["h1"] + p["m2"] * p["h2"] + mass * height
    k_u = p["a"] * p["Km"] / p["R"]  # torque per volt
    k_w = p["a"] ** 2 * p["Km"] * p["Ke"] / p["R"]  # torque per rad/s of phi_dot
    # tau = k_u U - k_w phi_dot; theta_ddot = (b g theta - tau) / j0;
    # phi_ddot = tau / I2 - theta_ddot
    row_t = np.array([b * p["g"] / j0, 0.0, k_w / j0])
    A = np.array([[0.0, 1.0, 0.0], row_t, -row_t + np.array([0.0, 0.0, -k_w / p["I2"]])])
    B = np.array([[0.0], [-k_u / j0], [k_u / j0 + k_u / p["I2"]]])
    return A, B


def _closed_loop(p: dict[str, float], mass: float, height: float, ctrl) -> np.ndarray:
    """Eigenvalues with a tilt-error controller: e = -theta, U = Cc xc + Dc e."""
    A, B = _plant(p, mass, height)
    Ac, Bc, Cc, Dc = (
        np.atleast_2d(np.asarray(m, dtype=float)) for m in (ctrl.A, ctrl.B, ctrl.C, ctrl.D)
    )
    m = np.array([[-1.0, 0.0, 0.0]])
    top = np.hstack([A + B @ Dc @ m, B @ Cc])
    bottom = np.hstack([Bc @ m, Ac])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def _zeta(ev: np.ndarray) -> float:
    return float(np.min(-ev.real / np.abs(ev)))


def _spec_file(tmp_path) -> str:
    p = TABLE_I
    lines = [
        f"{k} = [{getattr(p, k) * (1 - s)!r}, {getattr(p, k) * (1 + s)!r}]"
        for k, s in CORNERS.items()
    ]
    text = (
        textwrap.dedent(
            """\
        name = "robust_check"
        method = "hinf"
        [hinf]
        sensitivity = { num = [1.0], den = [1.0] }
        effort = { num = [1.0], den = [1.0] }
        [uncertainty]
        """
        )
        + "\n".join(lines)
        + f"\npayload_kg = [0.0, 5.0]\npayload_height_m = {HEIGHT}\n"
    )
    path = tmp_path / "robust_check.toml"
    path.write_text(text)
    return str(path)


def test_the_corner_margin_agrees_with_an_independent_eigenvalue_check(tmp_path) -> None:
    spec = load_spec(_spec_file(tmp_path))
    ctrl = controllers.load("designed_hinf_dpp")
    margin = robust_margin(spec.params, ctrl, uncertainty_set(spec))
    base = TABLE_I.to_dict()
    worst = np.inf
    count = 0
    for signs in itertools.product((-1, 1), repeat=3):
        p = dict(base)
        for (key, spread), s in zip(CORNERS.items(), signs, strict=True):
            p[key] = base[key] * (1 + s * spread)
        for mass in (0.0, 5.0):
            worst = min(worst, _zeta(_closed_loop(p, mass, HEIGHT, ctrl)))
            count += 1
    assert margin.corners == count == 16
    assert margin.min_damping_ratio == pytest.approx(worst, abs=1e-9)
    assert margin.min_damping_ratio < 0  # a corner with the payload is unstable
    assert margin.stable_corners < margin.corners


def test_the_nominal_payload_margin_is_the_reviews() -> None:
    ctrl = controllers.load("designed_hinf_dpp")
    ev = _closed_loop(TABLE_I.to_dict(), 5.0, HEIGHT, ctrl)
    k = int(np.argmin(-ev.real / np.abs(ev)))
    assert _zeta(ev) == pytest.approx(0.030, abs=0.001)  # the review's damping ratio
    assert ev[k].real == pytest.approx(-0.088, abs=0.001)
    assert abs(ev[k].imag) == pytest.approx(2.897, abs=0.01)
    from sbtwb_sim.design.uncertainty import UncertaintySet

    only = UncertaintySet({}, (0.0, 5.0), (HEIGHT, HEIGHT))
    margin = robust_margin(TABLE_I, ctrl, only)
    assert margin.min_damping_ratio == pytest.approx(_zeta(ev), abs=1e-9)
    kept = margin.largest_payload_kg
    assert np.max(_closed_loop(TABLE_I.to_dict(), kept, HEIGHT, ctrl).real) < 0
    assert np.max(_closed_loop(TABLE_I.to_dict(), kept + 0.0101, HEIGHT, ctrl).real) > 0
    assert kept == pytest.approx(5.24, abs=0.015)  # the review: lost at 5.24 kg


def test_bad_uncertainty_tables(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    for body, key in (
        ("m1 = [2.0, 1.0]", "uncertainty.m1"),
        ("m1 = [0.0, 1.0]", "uncertainty.m1"),
        ("payload_kg = [-1.0, 1.0]", "uncertainty.payload_kg"),
        ("wobble = [1.0, 2.0]", "uncertainty.wobble"),
        ('h1 = "high"', "uncertainty.h1"),
    ):
        path.write_text(
            'method = "hinf"\n[hinf]\nsensitivity = { num = [1.0], den = [1.0] }\n'
            f"effort = {{ num = [1.0], den = [1.0] }}\n[uncertainty]\n{body}\n"
        )
        with pytest.raises(InputError) as info:
            load_spec(path)
        assert info.value.key == key and info.value.file == str(path)


def test_intervals_from_an_identified_parameter_file(tmp_path) -> None:
    from sbtwb_sim.design.uncertainty import UncertaintySet, read_intervals_file

    path = tmp_path / "params.toml"
    path.write_text(
        "m1 = 10.0\nh1 = 0.15\n"
        "[intervals]\nm1 = [9.5, 10.5]\nh1 = [0.14, 0.16]\nb_v = [-0.001, 0.002]\n"
    )
    base = UncertaintySet({"I1": (0.1, 0.2)}, (0.0, 5.0), (0.3, 0.3))
    unc = read_intervals_file(path, base)
    # the friction's (a bicycle parameter, not in eq. (5)) is left out
    assert unc.intervals == {"m1": (9.5, 10.5), "h1": (0.14, 0.16)}
    assert unc.payload_kg == (0.0, 5.0)
    # [intervals] holds bicycle parameters only (sbtwb identify writes the sensors' elsewhere)
    path.write_text("m1 = 10.0\n[intervals]\nm1 = [9.5, 10.5]\ngyro_bias_rad_s = [0.001, 0.003]\n")
    with pytest.raises(InputError) as info:
        read_intervals_file(path, base)
    assert info.value.key == "intervals.gyro_bias_rad_s"
    path.write_text("m1 = 10.0\n")
    with pytest.raises(InputError) as info:
        read_intervals_file(path, base)
    assert info.value.key == "intervals"


def test_design_reports_the_margin_of_its_uncertainty_set(tmp_path, monkeypatch, capsys) -> None:
    """``sbtwb design`` on a spec with the corners and a payload interval: its report's margin is
    the independent check's (the synthesis and the MuJoCo target runs are tested elsewhere; here
    the synthesis returns the shipped controller and the target runs are skipped)."""
    import json

    import sbtwb_sim.design as design_mod
    from sbtwb_sim.cli import main
    from sbtwb_sim.design.hinf import HinfResult

    shipped = controllers.load("designed_hinf")
    monkeypatch.setattr(
        design_mod, "hinf_design", lambda params, weights, name: HinfResult(shipped, 1.0, 1.2)
    )
    monkeypatch.setattr(design_mod, "check_targets", lambda ctrl, spec, name: {})
    out = tmp_path / "out.toml"
    assert main(["design", _spec_file(tmp_path), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    margin = report["controllers"]["robust_check"]["robust_margin"]
    base = TABLE_I.to_dict()
    worst = np.inf
    for signs in itertools.product((-1, 1), repeat=3):
        moved = {k: base[k] * (1 + s * d) for (k, d), s in zip(CORNERS.items(), signs, strict=True)}
        p = {**base, **moved}
        for mass in (0.0, 5.0):
            worst = min(worst, _zeta(_closed_loop(p, mass, HEIGHT, shipped)))
    assert margin["min_damping_ratio"] == pytest.approx(worst, abs=1e-9)
    assert margin["corners"] == 16 and margin["stable_corners"] == 14
    assert report["uncertainty"]["payload_kg"] == [0.0, 5.0]


def test_design_uncertainty_file_without_intervals_is_one_line(tmp_path, capsys) -> None:
    from sbtwb_sim.cli import main

    params = tmp_path / "params.toml"
    params.write_text("m1 = 10.0\n")
    out = tmp_path / "out.toml"
    assert main(["design", "hinf_15v", "--out", str(out), "--uncertainty", str(params)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(params) in err[0] and "intervals" in err[0]
    assert not out.exists()


def test_a_tie_in_the_lqg_search_goes_to_the_larger_robust_damping() -> None:
    from sbtwb_sim.design.lqg import Candidate, _better, lqg_controller, lqr_gain

    spec = load_spec("lqg_15v")

    def cand(qz: float, qw: float, score: float):
        K = lqr_gain(spec.params, spec.lqg, qz, qw)
        ctrl = lqg_controller(spec.params, K, spec.inputs, spec.lqg)
        return Candidate(qz, qw, K.ravel().tolist(), [], True, score=score), ctrl

    (weak, weak_ctrl), (firm, firm_ctrl) = cand(1e4, 0.01, 1.0), cand(1e8, 100.0, 1.0)
    assert _better(firm, firm_ctrl, weak, weak_ctrl, spec)
    assert not _better(weak, weak_ctrl, firm, firm_ctrl, spec)
    assert weak.min_damping_ratio < firm.min_damping_ratio  # type: ignore[operator]
    lower, lower_ctrl = cand(1e8, 100.0, 0.9)
    assert not _better(lower, lower_ctrl, weak, weak_ctrl, spec)  # the score comes first
