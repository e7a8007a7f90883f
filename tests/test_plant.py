"""The plant of eq. (5)/(6) against the values the paper prints, and the parameter file I/O."""

from __future__ import annotations

import numpy as np
import pytest

from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import BikeParameters, linear_plant, load_parameters, save_parameters

PRINTED_A = np.array([[0, 1, 0], [42.6718, 0, 0.0125], [-42.6718, 0, -0.2148]])
PRINTED_B = np.array([[0], [-0.2962], [5.0959]])
PRINTED_DEN = [1, 0.2148, -42.67, -8.633]  # eq. (6)
PRINTED_NUM_S = -0.2962


def _sig4_equal(a: float, b: float) -> bool:
    """Equal to 4 significant digits (both rounded)."""
    if a == 0 or b == 0:
        return a == b
    return float(f"{a:.4g}") == float(f"{b:.4g}")


def test_matrices_match_printed_to_4_significant_digits() -> None:
    plant = linear_plant()
    for computed, printed in ((plant.A, PRINTED_A), (plant.B, PRINTED_B)):
        for c, p in zip(computed.ravel(), printed.ravel(), strict=True):
            # the paper prints 0.0125 for 0.012483 (3 digits): compare at the printed precision
            digits = len(f"{abs(p):.6g}".replace(".", "").lstrip("0")) if p else 0
            sig = min(4, digits) if p else 0
            if p == 0:
                assert c == 0.0
            else:
                assert float(f"{c:.{sig}g}") == float(f"{p:.{sig}g}"), (c, p)
    np.testing.assert_array_equal(plant.C, [[1, 0, 0]])
    np.testing.assert_array_equal(plant.D, [[0]])


def test_transfer_function_eq6_with_exact_zero_at_origin() -> None:
    plant = linear_plant()
    # characteristic polynomial (from the 3x3 eigenvalues; a cubic is harmless)
    den = np.real(np.poly(plant.A))
    for c, p in zip(den, PRINTED_DEN, strict=True):
        assert _sig4_equal(c, p), (c, p)
    # numerator b2 s^2 + b1 s + b0 from Markov parameters: b2 = CB, b1 = CAB + a1 CB,
    # b0 = CA^2B + a1 CAB + a2 CB
    A, B, C = plant.A, plant.B, plant.C
    m0, m1, m2 = (C @ B).item(), (C @ A @ B).item(), (C @ A @ A @ B).item()
    b2 = m0
    b1 = m1 + den[1] * m0
    b0 = m2 + den[1] * m1 + den[2] * m0
    assert b2 == 0.0
    assert _sig4_equal(b1, PRINTED_NUM_S)
    # the zero at s = 0 is exact up to rounding of the entries (printed -3.288e-17)
    assert abs(b0) <= 1e-13 * abs(b1)
    zeros = plant.zeros()
    assert zeros.size == 1 and abs(zeros[0]) < 1e-12


def test_gear_ratio_enters_back_emf_squared() -> None:
    p = BikeParameters(a=2.0)
    A = linear_plant(p).A
    j = p.total_inertia - p.I2
    assert A[1, 2] == pytest.approx(4 * p.Km * p.Ke / (p.R * j))
    assert linear_plant(p).B[1, 0] == pytest.approx(-2 * p.Km / (p.R * j))


def test_parameters_roundtrip_toml(tmp_path) -> None:
    p = BikeParameters(m1=12.5, h2=0.3)
    path = tmp_path / "bike.toml"
    save_parameters(p, path)
    assert load_parameters(path) == p


def test_parameters_partial_file_takes_defaults(tmp_path) -> None:
    path = tmp_path / "bike.toml"
    path.write_text("[bike]\nm2 = 5.0\n")
    p = load_parameters(path)
    assert p.m2 == 5.0 and p.m1 == BikeParameters().m1


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[bike]\nmass = 1.0\n", "mass"),
        ("[bike]\nm1 = -1.0\n", "m1 = -1.0"),
        ("[bike]\nm1 = 'heavy'\n", "m1 = 'heavy'"),
        ("[bike\nm1 = 1\n", "not valid TOML"),
    ],
)
def test_bad_parameter_files_name_file_key_value(tmp_path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_parameters(path)
    line = info.value.one_line()
    assert str(path) in line and fragment in line and "\n" not in line
