"""Smoke test of bench/mor_benchmarks.py's machinery on the SLICOT ``build`` model (n = 48)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))

from mor.hinf import HSV_BOUND_METHODS  # noqa: E402
from mor.methods import PROJECT_METHODS  # noqa: E402
from mor.models import load_slicot, unstable_variant  # noqa: E402
from mor.suite import run_model  # noqa: E402


@pytest.fixture(scope="module")
def build_records() -> tuple[list[dict], dict]:
    model = load_slicot("build")
    return run_model(model, PROJECT_METHODS, (5, 10), log=lambda _line: None)


def test_build_loads_as_float64_dense() -> None:
    model = load_slicot("build")
    sys_ = model.system
    assert model.n == 48 and sys_.ninputs == 1 and sys_.noutputs == 1
    for mat in (sys_.A, sys_.B, sys_.C, sys_.D):
        assert isinstance(mat, np.ndarray) and mat.dtype == np.float64
    # C is stored as uint8 in the file: the cast must keep its values, not wrap them
    assert np.abs(sys_.C).max() > 0
    assert np.all(np.linalg.eigvals(sys_.A).real < 0)


def test_every_method_has_a_finite_error(build_records: tuple[list[dict], dict]) -> None:
    records, info = build_records
    assert info["n_unstable"] == 0
    seen = {(r["method"], r["order_requested"]) for r in records}
    assert seen == {(m, o) for m in PROJECT_METHODS for o in (5, 10)}
    for r in records:
        assert r["failure"] is None, r
        assert math.isfinite(r["hinf_error"]) and r["hinf_error"] > 0.0, r
        assert r["order"] in (
            r["order_requested"] - 1,
            r["order_requested"],
            r["order_requested"] + 1,
        )
        assert r["seconds"] >= 0.0


def test_balanced_truncation_error_under_its_bound(build_records: tuple[list[dict], dict]) -> None:
    records, _ = build_records
    bt = [r for r in records if r["method"] == "balanced"]
    assert len(bt) == 2
    for r in bt:
        assert r["bound"] is not None
        assert r["hinf_error"] <= r["bound"] * (1 + 1e-8), r
    # the pole-ranking methods have no a-priori bound
    for r in records:
        assert (r["bound"] is not None) == (r["method"] in HSV_BOUND_METHODS)


def test_unstable_variant_keeps_the_error_finite() -> None:
    variant = unstable_variant(load_slicot("build"), rhp_pairs=1)
    poles = np.linalg.eigvals(variant.system.A)
    assert np.sum(poles.real > 0) == 2 and np.sum(poles == 0) == 2
    records, info = run_model(variant, ("dpp", "balanced"), (10,), log=lambda _line: None)
    assert info["n_unstable"] == 4
    for r in records:
        assert r["failure"] is None and math.isfinite(r["hinf_error"]), r
