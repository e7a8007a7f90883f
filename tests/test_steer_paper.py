"""The paper's steerable bicycle as a Whipple bicycle (steering free, flywheel locked)."""

from __future__ import annotations

import pytest

from sbtwb_sim.bicycle.benchmark import eigenvalues
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.validation.steer import mujoco_eigenvalues, relative_errors
from sbtwb_sim.validation.steer_paper import steerable_as_whipple
from sbtwb_sim.wheel_parameters import WheelParameters


def test_the_conversion_keeps_table_one():
    """Total mass, centre of mass height and roll inertia about the contact line of the four
    Whipple bodies are Table I's m1 + m2, (m1 h1 + m2 h2) / (m1 + m2) and I1 + m1 h1^2 + I2 +
    m2 h2^2 (the flywheel locked: its moment about its axle is the frame's)."""
    p, w = BikeParameters(), WheelParameters()
    b = steerable_as_whipple(p, w)
    masses = (b.mR, b.mB, b.mH, b.mF)
    heights = (b.rR, -b.zB, -b.zH, b.rF)
    total = sum(masses)
    assert total == pytest.approx(p.m1 + p.m2, rel=1e-12)
    com = sum(m * h for m, h in zip(masses, heights, strict=True)) / total
    assert com == pytest.approx((p.m1 * p.h1 + p.m2 * p.h2) / total, abs=1e-12)
    roll = (
        b.IRxx + b.mR * b.rR**2 + b.IBxx + b.mB * b.zB**2
        + b.IHxx + b.mH * b.zH**2 + b.IFxx + b.mF * b.rF**2
    )  # fmt: skip
    assert roll == pytest.approx(p.I1 + p.m1 * p.h1**2 + p.I2 + p.m2 * p.h2**2, rel=1e-9)
    assert b.w == w.wheelbase_m and b.rR == b.rF == w.wheel_radius_m


@pytest.mark.parametrize("speed", [1.0, 3.0, 6.0])
def test_mujoco_and_the_formulae_agree_on_the_converted_bicycle(speed):
    b = steerable_as_whipple()
    err = relative_errors(mujoco_eigenvalues(b, speed), eigenvalues(b, speed))
    assert err.max() < 0.02
