"""The float32 question (issue 11, item 4): which realisation keeps the controller's poles."""

from __future__ import annotations

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.export import realize
from sbtwb_sim.export.precision import (
    direct_form,
    matched_pole_shift,
    replay,
    response_error,
    rounded_poles,
    schur_form,
)

EPS32 = float(np.finfo(np.float32).eps)


def _dc(name: str):
    return realize(controllers.load(name), 1000.0).discrete


@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp4"])
def test_schur_form_is_an_orthogonal_change_of_coordinates(name: str) -> None:
    dc = _dc(name)
    T, B, C, D = schur_form(dc)
    z = np.exp(0.3j)
    n = dc.order
    h = (dc.C @ np.linalg.solve(z * np.eye(n) - dc.A, dc.B) + dc.D)[0, 0]
    hs = (C @ np.linalg.solve(z * np.eye(n) - T, B) + D)[0, 0]
    assert abs(hs - h) <= 1e-9 * abs(h)
    assert np.allclose(np.tril(T, -2), 0.0)  # quasi-triangular


@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp5", "paper_dpp4"])
def test_state_space_forms_keep_their_poles_in_float32(name: str) -> None:
    """Rounding a (quasi-)triangular or balanced cascade moves each pole by about eps32."""
    dc = _dc(name)
    exact = np.linalg.eigvals(dc.A)
    for kind in ("cascade", "schur"):
        shift = matched_pole_shift(rounded_poles(kind, dc, np.float32), exact)
        assert shift <= 16 * EPS32, (kind, shift)


def test_the_printed_polynomial_of_eq7_loses_its_poles_even_in_float64() -> None:
    """One denominator of degree 15 in z: the roots leave the unit disc (the companion form)."""
    dc = _dc("paper_r15")
    exact = np.linalg.eigvals(dc.A)
    assert np.sum(np.abs(exact) > 1 + 1e-9) == 1  # the pole at +10.3 rad/s only
    poles = rounded_poles("direct", dc, np.float64)
    assert np.sum(np.abs(poles) > 1 + 1e-9) > 1
    assert matched_pole_shift(poles, exact) > 1e-2


def test_the_double_pole_at_one_is_exact_in_float32_sections() -> None:
    """Tustin maps s = 0 to z = 1; the section z^2 - 2 z + 1 is exact in any binary format."""
    dc = _dc("paper_dpp4")
    poles = rounded_poles("sos", dc, np.float32)
    assert np.sum(np.abs(poles - 1.0) <= 1e-12) == 2


def test_direct_form_is_the_product_of_the_sections() -> None:
    dc = _dc("paper_dpp4")
    b, a = direct_form(dc)
    z = np.exp(0.7j)
    h = np.polyval(b, z) / np.polyval(a, z)
    ref = (dc.C @ np.linalg.solve(z * np.eye(dc.order) - dc.A, dc.B) + dc.D)[0, 0]
    assert abs(h - ref) <= 1e-6 * abs(ref)


def test_float64_replays_agree_and_float32_sections_are_worse_than_state_space() -> None:
    dc = _dc("paper_dpp4")
    t = np.arange(500) * dc.dt
    e = 0.01 * np.cos(2 * np.pi * 3.0 * t) * np.exp(-t)
    ref = replay("cascade", dc, e, np.float64)
    scale = np.maximum.accumulate(np.abs(ref))
    for kind in ("schur", "sos"):
        assert np.max(np.abs(replay(kind, dc, e, np.float64) - ref) / scale) <= 1e-9
    assert response_error("cascade", dc, np.float64) == 0.0
    assert response_error("sos", dc, np.float32) > response_error("cascade", dc, np.float32)
