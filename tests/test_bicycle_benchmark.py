"""The library's benchmark bicycle against the published values of Meijaard et al. (2007).

Source of every expected number: J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab,
"Linearized dynamics equations for the balance and steer of a bicycle: a benchmark and review",
Proc. R. Soc. A 463 (2007) 1955-1982, doi 10.1098/rspa.2007.1857:

- the matrices M, C1, K0, K2 of the benchmark bicycle as the paper prints them for Table 1's
  parameters (14 decimals), the benchmark's results beside Table 2;
- Table 2: (a) the characteristic speeds (weave speed v_w, capsize speed v_c), (b) the
  eigenvalues at v = 0, (c) the eigenvalues (weave pair, capsize, castering) at v = 1, ..., 10 m/s.

The numbers are copied from the paper, not produced by this code. The parameter set under test is
the shipped file ``params/benchmark_bicycle.toml`` (Table 1), read by ``load_bicycle``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sbtwb_sim.bicycle import (
    BenchmarkBicycle,
    capsize_speed,
    eigenvalues,
    linear_matrices,
    load_bicycle,
    weave_speed,
)
from sbtwb_sim.bicycle.benchmark import BICYCLE_KEYS, benchmark_path
from sbtwb_sim.bicycle.speeds import crossing_speed
from sbtwb_sim.errors import InputError

# Meijaard et al. 2007, the benchmark's coefficient matrices as printed (14 decimals).
PUBLISHED_MATRICES = {
    "M": [[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]],
    "C1": [[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]],
    "K0": [[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]],
    "K2": [[0.0, 76.59734589573222], [0.0, 2.65431523794604]],
}

# Meijaard et al. 2007, Table 2(a): the weave and capsize speeds [m/s].
PUBLISHED_WEAVE_SPEED = 4.29238253634111
PUBLISHED_CAPSIZE_SPEED = 6.02426201538837

# Meijaard et al. 2007, Table 2(b) (v = 0: +-lambda_s1, +-lambda_s2) and 2(c) (v = 1..10 m/s):
# v -> (weave Re, weave Im, capsize, castering) [1/s]; at v = 0 the "weave" entries are the two
# real roots 3.13164324790656 and 5.53094371765393 with their negatives as capsize and castering.
PUBLISHED_TABLE_2 = {
    1: (3.52696170990070, 0.80774027519930, -3.13423125066578, -7.11008014637442),
    2: (2.68234517512745, 1.68066296590675, -3.07158645641514, -8.67387984831735),
    3: (1.70675605663975, 2.31582447384325, -2.63366137253667, -10.35101467245920),
    4: (0.41325331521125, 3.07910818603206, -1.42944427361326, -12.15861426576447),
    5: (-0.77534188219585, 4.46486771378823, -0.32286642900409, -14.07838969279822),
    6: (-1.52644486584142, 5.87673060598709, -0.00406690076970, -16.08537123098026),
    7: (-2.13875644258362, 7.19525913329805, 0.10268170574766, -18.15788466125262),
    8: (-2.69348683581097, 8.46037971396931, 0.14327879765713, -20.27940894394569),
    9: (-3.21675402252485, 9.69377351531791, 0.15790184030917, -22.43788559040858),
    10: (-3.72016840437287, 10.90681139476287, 0.16105338653172, -24.62459635017404),
}
PUBLISHED_STANDSTILL = (3.13164324790656, 5.53094371765393)  # Table 2(b), v = 0, +- each


def _published_eigenvalues(v: int) -> np.ndarray:
    if v == 0:
        s1, s2 = PUBLISHED_STANDSTILL
        values = [s1, -s1, s2, -s2]
    else:
        re, im, capsize, castering = PUBLISHED_TABLE_2[v]
        values = [complex(re, im), complex(re, -im), capsize, castering]
    return np.sort_complex(np.array(values, dtype=complex))


@pytest.fixture(scope="module")
def benchmark() -> BenchmarkBicycle:
    return load_bicycle(benchmark_path())


@pytest.mark.parametrize("name", list(PUBLISHED_MATRICES))
def test_matrices_equal_the_published_ones(benchmark, name) -> None:
    got = dict(zip(("M", "C1", "K0", "K2"), linear_matrices(benchmark), strict=True))[name]
    np.testing.assert_allclose(got, PUBLISHED_MATRICES[name], rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("v", range(11))
def test_eigenvalues_equal_table_2(benchmark, v) -> None:
    got = eigenvalues(benchmark, float(v))
    expected = _published_eigenvalues(v)
    assert got.shape == (4,)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-10)


def test_weave_and_capsize_speeds_equal_table_2(benchmark) -> None:
    assert abs(weave_speed(benchmark) - PUBLISHED_WEAVE_SPEED) <= 1e-8
    assert abs(capsize_speed(benchmark) - PUBLISHED_CAPSIZE_SPEED) <= 1e-8


def test_self_stable_band_has_the_signs_of_table_2(benchmark) -> None:
    """Inside (v_w, v_c) every real part is negative; at 3 m/s the weave grows, at 7 m/s the
    capsize mode does (Table 2(c))."""
    assert np.max(eigenvalues(benchmark, 5.0).real) < 0.0
    assert np.max(eigenvalues(benchmark, 3.0).real) > 0.0
    assert np.max(eigenvalues(benchmark, 7.0).real) > 0.0


def test_the_default_file_is_the_benchmark(benchmark) -> None:
    assert load_bicycle() == benchmark
    assert benchmark.lam == math.pi / 10
    assert len(BICYCLE_KEYS) == 26


def test_a_bicycle_without_a_crossing_has_no_speed() -> None:
    """A stable-everywhere system (no sign change on the grid) gives None, not a guess."""

    def stable(v: float) -> list[complex]:
        return [complex(-1.0, 2.0), complex(-1.0, -2.0), -0.5 - v, -3.0]

    assert crossing_speed(stable, "weave", [0.0, 1.0, 2.0]) is None
    assert crossing_speed(stable, "capsize", [0.0, 1.0, 2.0]) is None


def test_crossing_speed_finds_a_linear_root() -> None:
    """Re(weave) = 2 - v and capsize = v - 3: roots at 2 and 3 m/s exactly."""

    def modes(v: float) -> list[complex]:
        return [complex(2.0 - v, 1.0), complex(2.0 - v, -1.0), v - 3.0, -10.0]

    grid = [0.5 * i for i in range(11)]
    assert crossing_speed(modes, "weave", grid) == pytest.approx(2.0, abs=1e-12)
    assert crossing_speed(modes, "capsize", grid) == pytest.approx(3.0, abs=1e-12)
    with pytest.raises(ValueError):
        crossing_speed(modes, "wobble", grid)  # type: ignore[arg-type]


# ---------------------------------------------------------------- bad parameter sets


def _write(tmp_path: Path, changes: dict[str, object], drop: str | None = None) -> Path:
    """The benchmark file with some values replaced (a value of None deletes the key)."""
    lines = []
    for line in benchmark_path().read_text().splitlines():
        key = line.split("=")[0].strip() if "=" in line and not line.startswith("#") else None
        if key == drop:
            continue
        if key in changes:
            line = f"{key} = {changes[key]!r}".replace("'", '"')
        lines.append(line)
    extra = [f"{k} = {v!r}" for k, v in changes.items() if k not in {s.name for s in BICYCLE_KEYS}]
    path = tmp_path / "bike.toml"
    path.write_text("\n".join(lines + extra) + "\n")
    return path


BAD = {
    "negative mass": ({"mB": -85.0}, "mB = -85.0"),
    "zero wheel radius": ({"rF": 0.0}, "rF = 0.0"),
    "negative inertia": ({"IHxx": -0.05892}, "IHxx = -0.05892"),
    "not positive definite": ({"IBxz": 6.0}, "IBxz = 6.0"),
    "triangle inequality": ({"IByy": 30.0}, "IByy = 30.0"),
    "wheel polar moment": ({"IRyy": 0.2}, "IRyy = 0.2"),
    "tilt zero": ({"lam": 0.0}, "lam = 0.0"),
    "tilt negative": ({"lam": -0.1}, "lam = -0.1"),
    "tilt right angle": ({"lam": math.pi / 2}, f"lam = {math.pi / 2!r}"),
    "trail behind rear contact": ({"c": -1.5}, "c = -1.5"),
    "trail a wheelbase ahead": ({"c": 1.02}, "c = 1.02"),
    "mass centre below floor": ({"zB": 0.9}, "zB = 0.9"),
    "not a number": ({"w": "long"}, "w = 'long'"),
    "unknown key": ({"head_angle": 1.2}, "head_angle = 1.2"),
}


@pytest.mark.parametrize("changes,shown", list(BAD.values()), ids=list(BAD))
def test_a_bad_parameter_set_is_one_line_naming_file_key_value(tmp_path, changes, shown) -> None:
    path = _write(tmp_path, changes)
    with pytest.raises(InputError) as info:
        load_bicycle(path)
    line = str(info.value)
    assert "\n" not in line
    assert line.startswith(f"{path}: {shown}: "), line


def test_a_missing_key_is_named(tmp_path) -> None:
    path = _write(tmp_path, {}, drop="IFyy")
    with pytest.raises(InputError) as info:
        load_bicycle(path)
    assert str(info.value) == f"{path}: IFyy: missing (required)"


def test_negative_trail_within_the_wheelbase_is_allowed(tmp_path) -> None:
    """Negative trail (the front contact ahead of the steering axis's floor point) is unusual
    but physical."""
    bike = load_bicycle(_write(tmp_path, {"c": -0.04}))
    assert bike.c == -0.04


def test_the_dataclass_checks_its_own_values() -> None:
    values = {f.name: getattr(load_bicycle(), f.name) for f in BICYCLE_KEYS}
    with pytest.raises(InputError, match=r"^mF = -3\.0: "):
        BenchmarkBicycle(**{**values, "mF": -3.0})
    assert BenchmarkBicycle(**{**values, "mF": 3}).mF == 3.0


# ---------------------------------------------------------------- other bicycles, by theory


def _characteristic(params: BenchmarkBicycle, v: float) -> np.ndarray:
    """det(M s^2 + v C1 s + g K0 + v^2 K2) as polynomial coefficients, highest power first,
    multiplied out by hand (no eigenvalue solver)."""
    M, C1, K0, K2 = linear_matrices(params)
    K = params.g * K0 + v**2 * K2
    entry = [[np.array([M[i, j], v * C1[i, j], K[i, j]]) for j in range(2)] for i in range(2)]
    return np.polysub(np.polymul(entry[0][0], entry[1][1]), np.polymul(entry[0][1], entry[1][0]))


def _hurwitz3(a: np.ndarray) -> float:
    """The third Hurwitz determinant of a quartic: zero where a complex pair crosses the
    imaginary axis (Routh-Hurwitz)."""
    a4, a3, a2, a1, a0 = a
    return a3 * a2 * a1 - a4 * a1**2 - a3**2 * a0


SCALE = st.floats(0.85, 1.15)


@settings(max_examples=12)
@given(mass=SCALE, height=SCALE, trail=SCALE, tilt=SCALE, wheel=SCALE)
def test_speeds_of_other_bicycles_are_the_hurwitz_and_static_roots(
    mass, height, trail, tilt, wheel
) -> None:
    """For bicycles near the benchmark, the weave speed is where the third Hurwitz determinant
    of the characteristic polynomial changes sign and the capsize speed where its constant term
    det(g K0 + v^2 K2) does (a real root through zero), both found without eigenvalues; and M is
    positive definite (kinetic energy)."""
    base = load_bicycle()
    values = {f.name: getattr(base, f.name) for f in BICYCLE_KEYS}
    values.update(
        mB=base.mB * mass, zB=base.zB * height, c=base.c * trail, lam=base.lam * tilt,
        IRxx=base.IRxx * wheel, IRyy=base.IRyy * wheel,
        IFxx=base.IFxx * wheel, IFyy=base.IFyy * wheel,
    )  # fmt: skip
    bike = BenchmarkBicycle(**values)
    assert np.all(np.linalg.eigvalsh(linear_matrices(bike)[0]) > 0.0)
    vw, vc = weave_speed(bike), capsize_speed(bike)
    assume(vw is not None and vc is not None)
    eps = 1e-6
    h_lo, h_hi = (_hurwitz3(_characteristic(bike, v)) for v in (vw - eps, vw + eps))
    assert h_lo * h_hi < 0.0
    a0_lo, a0_hi = _characteristic(bike, vc - eps)[-1], _characteristic(bike, vc + eps)[-1]
    assert a0_lo * a0_hi < 0.0
