"""The lean reference's ramp (``excitation.lean_ramp_s``): a rate-limited square wave."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sbtwb_sim.errors import InputError
from sbtwb_sim.sim.excitation import Excitation, read_excitation

T = 1e-3  # [s] the loop period


def _square(ex: Excitation, samples: int) -> np.ndarray:
    """The square wave as the format defines it: 0 before start_s, +lean in the first half
    period, -lean in the second [rad]."""
    t = np.arange(samples) * T
    half = np.floor((t - ex.start_s + 1e-12) / (ex.lean_period_s / 2)).astype(int)
    wave = np.where(half % 2 == 0, 1.0, -1.0) * math.radians(ex.lean_deg)
    return np.where(t >= ex.start_s - 1e-12, wave, 0.0)


def test_default_is_the_square_wave():
    ex = Excitation(lean_deg=2.0, lean_period_s=10.0, start_s=1.0)
    _, lean = ex.signals(T, 30001)
    assert np.array_equal(lean, _square(ex, 30001))


def test_ramp_slope_and_levels():
    ex = Excitation(lean_deg=2.0, lean_period_s=10.0, start_s=1.0, lean_ramp_s=2.0)
    _, lean = ex.signals(T, 30001)
    top = math.radians(2.0)
    slope = 2 * top / 2.0  # [rad/s]: a switch from -lean to +lean in lean_ramp_s
    assert np.max(np.abs(np.diff(lean))) == pytest.approx(slope * T, rel=1e-12)
    assert np.all(lean[:1000] == 0.0)
    # the first rise from 0 takes half the ramp: +lean from 2 s on, until the switch at 6 s
    assert lean[1500] == pytest.approx(0.5 * top, abs=slope * T)  # within one sample
    assert np.allclose(lean[2001:6000], top)
    # the switch at 6 s: zero crossing one second later, -lean two seconds later
    assert lean[7000] == pytest.approx(0.0, abs=slope * T)
    assert np.allclose(lean[8001:11000], -top)
    assert np.max(np.abs(lean)) == pytest.approx(top)


def test_ramp_read_from_a_table_and_its_bound():
    assert read_excitation({"lean_ramp_s": 1.5}, "x.toml").lean_ramp_s == 1.5
    assert read_excitation({}, "x.toml").lean_ramp_s == 0.0
    with pytest.raises(InputError, match="lean_ramp_s"):
        read_excitation({"lean_ramp_s": 6.0, "lean_period_s": 10.0}, "x.toml")
    with pytest.raises(InputError, match="lean_ramp_s"):
        read_excitation({"lean_ramp_s": -1.0}, "x.toml")
