"""Step 3's dependence on the starting order and the coordinates, on a small budget."""

from __future__ import annotations

import pytest

from sbtwb_sim import controllers
from sbtwb_sim.paper import sensitivity
from sbtwb_sim.plant import linear_plant


@pytest.fixture(scope="module")
def setup():
    return controllers.load("paper_r15"), linear_plant()


def test_start_order_study_fractions(setup) -> None:
    full, plant = setup
    out = sensitivity.start_order_study(full, plant, m=30, mujoco=False)
    freq = out["first_pick_frequency"]
    assert sum(freq.values()) == pytest.approx(1.0)
    assert len(freq) > 1  # the first pick depends on the starting order
    for r in (4, 5):
        f = out[f"order{r}_stable_fraction"]
        assert 0.0 <= f <= 1.0
        kept = out[f"order{r}_kept_sets"]
        assert sum(k["fraction"] for k in kept) + out[f"order{r}_not_producible_fraction"] == (
            pytest.approx(1.0)
        )
        # the fraction judged stable is the weight of the kept sets judged stable
        assert f == pytest.approx(sum(k["fraction"] for k in kept if k["verdict"] == "stable"))
    # seeded: the same numbers again
    again = sensitivity.start_order_study(full, plant, m=30, mujoco=False)
    assert again["first_pick_frequency"] == freq


def test_front_variant_is_position_independent(setup) -> None:
    full, plant = setup
    out = sensitivity.front_variant(full, plant, mujoco=False)
    assert out["ranking"][0]["pole"].real == pytest.approx(-0.20228, abs=1e-4)
    assert out["order4"]["available"]


@pytest.mark.slow
def test_coordinate_invariance_all_seeds(setup) -> None:
    full, plant = setup
    out = sensitivity.coordinate_invariance(full, plant, mujoco=False)
    assert out["n_unstable"] == [3] * 20
    # invariant in theory: every seed gives the transfer function of the loaded coordinates
    assert out["order4_unchanged_fraction"] == out["order5_unchanged_fraction"] == 1.0
    assert out["given_coordinates"]["n_unstable"] == [3] * 20
