"""MuJoCo's Whipple bicycle linearised about straight running, against the published benchmark."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from steer_reference import (
    CAPSIZE_SPEED_M_S,
    TABLE2_AT_5_M_S,
    WEAVE_SPEED_M_S,
    PublishedBicycle,
    published_eigenvalues,
)

from sbtwb_sim.physics.steer_build import SteerIndex, steer_spec
from sbtwb_sim.validation.steer import (
    capsize_speed,
    linearise_lean_steer,
    mujoco_eigenvalues,
    relative_errors,
    weave_speed,
)

BIKE = PublishedBicycle()
ACCEPTANCE = 0.02  # the 2 % on |dl| / max(|l|, 1 1/s)


def test_reference_matrices_reproduce_table2():
    """The published matrices give the published eigenvalues (guards the transcription)."""
    got = published_eigenvalues(5.0)
    assert np.allclose(
        got, TABLE2_AT_5_M_S[np.lexsort((TABLE2_AT_5_M_S.imag, TABLE2_AT_5_M_S.real))], atol=1e-10
    )


def test_model_carries_the_benchmark_mass_and_centre_of_mass():
    """Total mass and centre of mass of the compiled model are Table 1's (hand sums)."""
    model = steer_spec(BIKE).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    b = BIKE
    masses = (b.mR, b.mB, b.mH, b.mF)
    xs = (0.0, b.xB, b.xH, b.w)
    zs = (b.rR, -b.zB, -b.zH, b.rF)  # heights above the floor, z up
    total = sum(masses)
    root = SteerIndex(model).rear_frame
    assert model.body_subtreemass[root] == pytest.approx(total, rel=1e-12)
    com = data.subtree_com[root]
    assert com[0] == pytest.approx(
        sum(m * x for m, x in zip(masses, xs, strict=True)) / total, abs=1e-9
    )
    assert com[2] == pytest.approx(
        sum(m * z for m, z in zip(masses, zs, strict=True)) / total, abs=1e-9
    )


@pytest.mark.parametrize("speed", [0.0, 2.0, 5.0, 8.0])
def test_eigenvalues_at_key_speeds(speed):
    got = mujoco_eigenvalues(BIKE, speed)
    assert got.shape == (4,)
    assert relative_errors(got, published_eigenvalues(speed)).max() < ACCEPTANCE


def test_eigenvalues_every_half_metre_per_second():
    for speed in np.arange(0.0, 10.0 + 1e-9, 0.5):
        err = relative_errors(mujoco_eigenvalues(BIKE, speed), published_eigenvalues(speed))
        assert err.max() < ACCEPTANCE, (speed, err)


def test_lean_steer_modes_are_well_separated_from_the_tyre_creep():
    """The two discarded eigenvalues are far faster than the four kept ones."""
    assert linearise_lean_steer(BIKE, 10.0).separation > 20.0


def test_weave_and_capsize_speeds():
    assert weave_speed(BIKE) == pytest.approx(WEAVE_SPEED_M_S, rel=ACCEPTANCE)
    assert capsize_speed(BIKE) == pytest.approx(CAPSIZE_SPEED_M_S, rel=ACCEPTANCE)


SCALE = st.floats(0.85, 1.15)


@settings(max_examples=6)
@given(rear=SCALE, front=SCALE, products=SCALE, geometry=SCALE, wheels=SCALE)
def test_other_bicycles_match_the_papers_formulae(rear, front, products, geometry, wheels):
    """Bicycles near the benchmark (every body's mass, centre and xz product, the trail, the
    steer axis tilt, the wheels' radii and inertias varied): MuJoCo's eigenvalues match the
    paper's Appendix A formulae (``sbtwb_sim.bicycle.benchmark``) within the 2 % at 1, 4 and
    7 m/s. A sign or frame error in the conversion of any body would show here."""
    from dataclasses import fields

    from sbtwb_sim.bicycle.benchmark import BenchmarkBicycle, eigenvalues, load_bicycle

    base = load_bicycle()
    values = {f.name: getattr(base, f.name) for f in fields(BenchmarkBicycle)}
    values.update(
        mB=base.mB * rear, xB=base.xB * rear, zB=base.zB / rear,
        mH=base.mH * front, xH=base.xH * (0.5 + front / 2), zH=base.zH * front,
        IBxz=base.IBxz * products, IHxz=base.IHxz * products,
        c=base.c * geometry, lam=base.lam * geometry,
        rF=base.rF * wheels, IFxx=base.IFxx * wheels, IFyy=base.IFyy * wheels,
        rR=base.rR / wheels, IRxx=base.IRxx / wheels, IRyy=base.IRyy / wheels,
    )  # fmt: skip
    bike = BenchmarkBicycle(**values)
    for speed in (1.0, 4.0, 7.0):
        err = relative_errors(mujoco_eigenvalues(bike, speed), eigenvalues(bike, speed))
        assert err.max() < ACCEPTANCE, (speed, err)


def test_a_contact_too_soft_to_tell_the_modes_apart_is_refused():
    """A 50 ms contact time constant makes the creep as slow as the castor mode at 10 m/s."""
    from sbtwb_sim.physics.steer_build import SteerContact

    soft = SteerContact(timestep_s=0.001, timeconst_s=0.05)
    with pytest.raises(ValueError, match="too soft"):
        mujoco_eigenvalues(BIKE, 10.0, soft)
