"""The lqg search's tie-break (design/lqg.py): robust damping up to the well-damped bound, then
the hold power on the real sensors."""

from __future__ import annotations

import numpy as np
import pytest

from sbtwb_sim.design.lqg import WELL_DAMPED, prefer


def _peak(zeta: float) -> float:
    """Largest |H(jw)| of H = 1 / (s^2 + 2 zeta s + 1) on a dense grid (numpy, no control)."""
    w = np.linspace(1e-4, 3.0, 300_001)
    return float(np.max(np.abs(1.0 / (-(w**2) + 2j * zeta * w + 1.0))))


def test_well_damped_is_where_the_resonance_peak_vanishes() -> None:
    # Second-order theory: a peak above the static gain 1 exists only for zeta < 1/sqrt(2).
    assert WELL_DAMPED == pytest.approx(0.5**0.5, rel=1e-15)
    assert _peak(WELL_DAMPED * 0.98) > 1.0 + 1e-4
    assert _peak(WELL_DAMPED) == pytest.approx(1.0, abs=1e-9)
    assert _peak(WELL_DAMPED * 1.02) == pytest.approx(1.0, abs=1e-9)


def _never() -> tuple[float, float]:
    raise AssertionError("the hold run is for two well-damped candidates only")


def test_below_the_bound_the_damping_decides_and_no_hold_run() -> None:
    assert prefer((0.95, 0.136), _never)  # well damped beats lightly damped
    assert not prefer((0.136, 0.95), _never)
    assert prefer((0.3, 0.2), _never)  # neither: the larger damping ratio
    assert not prefer((0.2, 0.3), _never)
    assert not prefer((0.2, 0.2), _never)  # a full tie keeps the earlier


def test_between_well_damped_candidates_the_hold_power_decides() -> None:
    assert prefer((0.95, 1.0), lambda: (10.0, 157.0))
    assert not prefer((1.0, 0.95), lambda: (157.0, 10.0))
    assert not prefer((1.0, 0.95), lambda: (10.0, 10.0))  # equal power: the earlier stays
    assert prefer((0.8, 1.0), lambda: (10.0, float("inf")))  # a hold run that is not balanced
    assert not prefer((0.8, 1.0), lambda: (float("inf"), float("inf")))


def test_hold_power_is_within_the_supply_and_stall_bound() -> None:
    # Physical bound: |U i| <= U_max^2 / R (the stall power at the full supply); the shipped
    # designed_lqg holds the balance from upright on the IMU and encoder, drawing some power.
    from sbtwb_sim import controllers
    from sbtwb_sim.design.evaluate import hold_power
    from sbtwb_sim.design.spec import load_spec

    spec = load_spec("lqg_15v")
    outcome, power = hold_power(controllers.load("designed_lqg"), spec, name="x", duration_s=2.0)
    assert outcome in ("balanced", "upright")
    assert 0.0 < power <= spec.supply_v**2 / spec.params.R
