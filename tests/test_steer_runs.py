"""The uncontrolled Whipple bicycle coasting in MuJoCo from a 0.5 deg lean, against the benchmark.

Expected behaviour from the published linear model (Meijaard et al. 2007, matrices of
tests/steer_reference.py): self-stable between the weave and capsize speeds (recovers at 5 m/s),
an unstable weave below (falls at 3 m/s), a slowly unstable capsize mode above (7 m/s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from steer_reference import C1, K0, K2, M, PublishedBicycle, published_eigenvalues

from sbtwb_sim.validation.steer_runs import coast

BIKE = PublishedBicycle()
LEAN0 = math.radians(0.5)


def _linear_lean(v: float, t: np.ndarray) -> np.ndarray:
    """The published linear model's lean [rad] from (lean0, 0, 0, 0) at the times ``t``."""
    mi = np.linalg.inv(M)
    a = np.block(
        [[np.zeros((2, 2)), np.eye(2)], [-mi @ (BIKE.g * K0 + v * v * K2), -mi @ (v * C1)]]
    )
    vals, vecs = np.linalg.eig(a)
    coef = np.linalg.solve(vecs, np.array([LEAN0, 0.0, 0.0, 0.0]))
    return (vecs[0] * coef * np.exp(np.outer(t, vals))).sum(axis=1).real


def test_recovers_at_5_m_s_as_the_linear_benchmark_does():
    run = coast(BIKE, 5.0, duration_s=5.0)
    assert not run.fell
    late = run.time_s > 4.0
    assert np.abs(run.lean_rad[late]).max() < 0.5 * LEAN0
    early = run.time_s <= 3.0
    ref = _linear_lean(5.0, run.time_s[early])
    nrms = np.sqrt(np.mean((run.lean_rad[early] - ref) ** 2)) / np.abs(ref).max()
    assert nrms < 0.02
    assert run.slip_m_s.max() < 1e-3  # no measurable slip: under 1 mm/s at 5 m/s
    assert run.speed_m_s[-1] == pytest.approx(5.0, rel=1e-3)  # coasting, no dissipation


def test_falls_at_3_m_s():
    run = coast(BIKE, 3.0, duration_s=5.0, fall_deg=10.0)
    assert run.fell
    assert run.time_s[-1] < 3.0


@pytest.mark.slow
def test_capsizes_slowly_at_7_m_s():
    run = coast(BIKE, 7.0, duration_s=10.0)
    assert not run.fell
    lean = np.abs(run.lean_rad)
    late = run.time_s >= 4.0
    assert np.all(np.diff(lean[late]) > 0.0)  # grows monotonically once the weave has died
    assert lean[-1] > 2.0 * LEAN0
    assert lean[-1] < math.radians(5.0)  # slowly
    t, y = run.time_s[late], np.log(lean[late])
    rate = np.polyfit(t, y, 1)[0]
    capsize = published_eigenvalues(7.0).real.max()
    assert rate == pytest.approx(capsize, rel=0.1)


def test_the_rear_drive_holds_a_commanded_speed():
    """In the self-stable band, the rear wheel's servo takes the bicycle from 5 to 5.5 m/s and it
    stays upright and straight (a drive torque is symmetric: it cannot lean the bicycle)."""
    import mujoco

    from sbtwb_sim.physics.steer_build import SteerIndex, steer_spec
    from sbtwb_sim.physics.steer_pose import drive_at, lean_steer, settle_rolling

    model = steer_spec(BIKE).compile()
    data = mujoco.MjData(model)
    index = SteerIndex(model)
    settle_rolling(model, data, index, BIKE, 5.0)
    drive_at(model, index, data, BIKE, 5.5, gain_n_m_s=20.0)
    mujoco.mj_step(model, data, round(2.0 / model.opt.timestep))
    assert data.qvel[index.root_dof] == pytest.approx(5.5, rel=1e-3)
    lean, steer, _, _ = lean_steer(data, index)
    assert abs(lean) < 1e-9 and abs(steer) < 1e-9
