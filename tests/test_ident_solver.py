"""The identification's solver and variables against independent references: scipy's
least_squares on the whole stacked problem, and the plant's own matrices of eq. (5)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import least_squares

from sbtwb_sim.ident.solver import solve
from sbtwb_sim.ident.variables import from_physical, to_physical
from sbtwb_sim.plant import BikeParameters, plant_matrices

T = np.linspace(0.0, 1.0, 40)


def _problem(windows: int, seed: int):
    """Windows of a decaying, driven response: window w's states (a, b), shared (p0, p1)."""
    rng = np.random.default_rng(seed)
    p_true = np.array([1.7, 0.4])
    z_true = rng.normal(size=(windows, 2))

    def model(p: np.ndarray, z: np.ndarray) -> np.ndarray:
        decay = np.exp(-p[0] * T)[None, :]
        return z[:, :1] * decay + z[:, 1:] * T[None, :] + p[1] * np.sin(3 * T)[None, :] ** 2

    data = model(p_true, z_true) + 0.01 * rng.normal(size=(windows, T.size))

    def residual(p: np.ndarray, z: np.ndarray) -> np.ndarray:
        return model(p, z) - data

    def jacobian(p: np.ndarray, z: np.ndarray):
        r = residual(p, z)
        jp = np.stack([(residual(p + h, z) - r) / 1e-7 for h in np.eye(2) * 1e-7], axis=2)
        jz = np.stack(
            [np.broadcast_to(np.exp(-p[0] * T), r.shape), np.broadcast_to(T, r.shape)], axis=2
        )
        return r, jp, jz

    # the solver's windows have three states (the project's theta, theta_dot, phi_dot); here
    # two suffice and the third moves nothing (its column is zero)

    def residual3(p: np.ndarray, z: np.ndarray) -> np.ndarray:
        return residual(p, z[:, :2])

    def jacobian3(p: np.ndarray, z: np.ndarray):
        r, jp, jz = jacobian(p, z[:, :2])
        return r, jp, np.concatenate([jz, np.zeros((*r.shape, 1))], axis=2)

    return residual, residual3, jacobian3, windows


def _scipy(residual, windows: int, p0: np.ndarray, bounds):
    """scipy's least_squares on the whole stacked problem (the parameters, then every window's
    two states, unbounded)."""

    def fun(v: np.ndarray) -> np.ndarray:
        return residual(v[:2], v[2:].reshape(windows, 2)).ravel()

    free = np.full(2 * windows, np.inf)
    return least_squares(
        fun,
        np.concatenate([p0, np.zeros(2 * windows)]),
        bounds=(np.concatenate([bounds[0], -free]), np.concatenate([bounds[1], free])),
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_solve_matches_scipy_on_the_stacked_problem(seed):
    residual, residual3, jacobian3, n = _problem(12, seed)
    p0, z0 = np.array([1.0, 0.0]), np.zeros((n, 3))
    bounds = (np.array([0.1, -5.0]), np.array([10.0, 5.0]))
    sol = solve(residual3, jacobian3, p0, z0, bounds, iterations=50, tolerance=1e-14)
    ref = _scipy(residual, n, p0, bounds)
    assert np.allclose(sol.p, ref.x[:2], rtol=1e-6, atol=1e-8)
    assert np.allclose(sol.z[:, :2].ravel(), ref.x[2:], rtol=1e-6, atol=1e-8)
    assert sol.cost == pytest.approx(2 * ref.cost, rel=1e-9)


def test_a_bound_holds_the_parameter_as_scipy_does():
    residual, residual3, jacobian3, n = _problem(8, 2)
    z0 = np.zeros((n, 3))
    bounds = (np.array([2.5, -5.0]), np.array([10.0, 5.0]))  # the true decay 1.7 is outside
    sol = solve(residual3, jacobian3, np.array([3.0, 0.0]), z0, bounds, iterations=60)
    ref = _scipy(residual, n, np.array([3.0, 0.0]), bounds)
    assert sol.p[0] == pytest.approx(2.5)
    assert ref.x[0] == pytest.approx(2.5)
    assert sol.p[1] == pytest.approx(ref.x[1], rel=1e-6)


def _physical(bike: BikeParameters) -> dict[str, float]:
    return {
        "B": bike.gravity_moment,
        "A": bike.total_inertia,
        "I2": bike.I2,
        "K": bike.Km,
        "R": bike.R,
        "b_v": bike.b_v,
        "tau_c": bike.tau_c,
    }


def test_variables_are_the_entries_of_eq5():
    # plant_matrices is eq. (5) itself, without friction
    bike = dataclasses.replace(BikeParameters(), I2=0.04, R=0.3)
    A, B, _, _ = plant_matrices(bike)
    v = from_physical(_physical(bike), bike.g, bike.a)
    assert v["A21"] == pytest.approx(A[1, 0], rel=1e-12)
    assert v["A23"] == pytest.approx(A[1, 2], rel=1e-12)
    assert v["B2"] == pytest.approx(-B[1, 0], rel=1e-12)


@pytest.mark.parametrize("held", [True, False])
def test_variables_map_back_to_the_bicycle(held):
    bike = dataclasses.replace(BikeParameters(), I2=0.04, R=0.3, b_v=3e-4, tau_c=0.02)
    physical = _physical(bike)
    v = from_physical(physical, bike.g, bike.a)
    back = to_physical(v, bike.g, bike.a, bike.b_v if held else None)
    for key, value in physical.items():
        assert back[key] == pytest.approx(value, rel=1e-10), key
