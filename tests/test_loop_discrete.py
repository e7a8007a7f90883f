"""Controller discretisation: mapped poles, kept structure, the per-sample update."""

from __future__ import annotations

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.discrete import DiscreteController, discretize
from sbtwb_sim.errors import InputError

T = 1e-3


def _match(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from a root of a to its nearest root of b (both directions)."""
    d1 = max(np.min(np.abs(b - z)) for z in a)
    d2 = max(np.min(np.abs(a - z)) for z in b)
    return float(max(d1, d2))


@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp4"])
def test_tustin_maps_every_pole(name: str) -> None:
    R = controllers.load(name)
    p = np.linalg.eigvals(R.A)
    dc = discretize(R, 1000.0, "tustin")
    assert dc.order == R.nstates
    mapped = (1 + p * T / 2) / (1 - p * T / 2)
    assert _match(dc.poles(), mapped) < 1e-9
    # the unstable pole near +10.31 rad/s stays outside the unit circle, the origin poles on it
    assert np.max(np.abs(dc.poles())) == pytest.approx(
        abs((1 + 10.31 * T / 2) / (1 - 10.31 * T / 2)), rel=1e-3
    )
    assert np.sum(np.abs(dc.poles() - 1.0) < 1e-9) == 2


def test_zoh_maps_every_pole() -> None:
    R = controllers.load("paper_r15")
    dc = discretize(R, 1000.0, "zoh")
    assert _match(dc.poles(), np.exp(np.linalg.eigvals(R.A) * T)) < 1e-9


def test_cascade_structure_is_kept() -> None:
    """The cascade's A is block lower triangular (2x2 blocks); so is the discrete one."""
    R = controllers.load("paper_r15")
    assert np.all(np.triu(R.A, 2) == 0.0)
    dc = discretize(R, 1000.0)
    assert np.max(np.abs(np.triu(dc.A, 2))) < 1e-12 * np.max(np.abs(dc.A))


def test_tustin_frequency_response_matches_the_continuous_one() -> None:
    """At w << 2/T the bilinear transform reproduces R(jw) (warping ~ (w T / 2)^2 / 3)."""
    R = controllers.load("paper_dpp4")
    dc = discretize(R, 1000.0).to_statespace()
    for w in (0.5, 5.0, 50.0):
        rc = complex(control.evalfr(R, 1j * w))
        rd = complex(control.evalfr(dc, np.exp(1j * w * T)))
        assert abs(rd - rc) / abs(rc) < 2 * (w * T / 2) ** 2 + 1e-9


def test_step_is_the_state_space_update() -> None:
    R = controllers.load("paper_dpp4")
    dc = discretize(R, 1000.0)
    rng = np.random.default_rng(0)
    e = rng.normal(size=200) * 1e-3
    u = np.array([dc.step(x) for x in e])
    sys = dc.to_statespace()
    ref = control.forced_response(sys, T=np.arange(200) * T, U=e).outputs
    np.testing.assert_allclose(u, ref, rtol=1e-10, atol=1e-12)
    dc.reset()
    assert np.all(dc.state == 0.0)
    assert dc.step(e[0]) == pytest.approx(u[0], rel=1e-15)


def test_static_gain_and_bad_input() -> None:
    dc = discretize(control.ss([], [], [], [[-3.0]]), 500.0)
    assert dc.order == 0 and dc.step(2.0) == -6.0
    assert isinstance(dc, DiscreteController)
    with pytest.raises(InputError):
        discretize(controllers.load("paper_dpp4"), 1000.0, "euler")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        discretize(controllers.load("paper_dpp4"), 0.0)
    with pytest.raises(InputError):
        discretize(control.ss(0.5, 1, 1, 0, 0.01), 1000.0)
