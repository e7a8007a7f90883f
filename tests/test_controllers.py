"""Every controller file against the roots of its printed polynomials, and the file format."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.poles import MARGINAL, UNSTABLE, classify

NAMES = ["paper_r15", "paper_dpp5", "paper_dpp4", "paper_dpp3", "paper_bt4", "paper_schur4"]


def _mp_roots(coefficients: list[float]) -> np.ndarray:
    """Reference roots in 80-digit arithmetic (independent of numpy's companion matrix)."""
    mpmath.mp.dps = 80
    c = [mpmath.mpf(repr(x)) for x in coefficients]
    while c and c[-1] == 0:  # exact zero roots
        c.pop()
    zeros_at_origin = len(coefficients) - len(c)
    roots = mpmath.polyroots(c[::-1], maxsteps=2000, extraprec=2000, asc=True) if len(c) > 1 else []
    return np.array([complex(r) for r in roots] + [0j] * zeros_at_origin)


def _match(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each root in ``a`` to its partner in ``b`` (greedy nearest matching)."""
    b = list(b)
    dist = []
    for z in a:
        k = int(np.argmin([abs(z - w) for w in b]))
        dist.append(abs(z - b.pop(k)))
    return np.array(dist)


def test_all_paper_files_present() -> None:
    assert set(NAMES) <= set(controllers.available())


@pytest.mark.parametrize("name", NAMES)
def test_poles_agree_with_printed_denominator_roots(name: str) -> None:
    spec = controllers.load_spec(name)
    reference = _mp_roots(spec.data["den"])
    poles = np.linalg.eigvals(spec.system.A)
    assert poles.size == reference.size == len(np.trim_zeros(spec.data["den"], "f")) - 1
    scale = max(1.0, float(np.max(np.abs(reference))))
    # every pole within 1e-9 of the spectral radius of its exact root
    assert np.all(_match(poles, reference) <= 1e-9 * scale), (poles, reference)


def test_r15_keeps_its_double_pole_at_origin_exactly() -> None:
    poles = np.linalg.eigvals(controllers.load("paper_r15").A)
    near = np.sort(np.abs(poles))[:2]
    assert near[0] == 0.0  # the exact root (no constant term in D)
    assert near[1] == pytest.approx(7.0683e-15, rel=1e-3)  # 1.49e-8 / 2.108e6
    labels, _ = classify(poles)
    assert np.count_nonzero(labels == MARGINAL) == 2  # the double pole at the origin
    unstable = poles[labels == UNSTABLE]
    assert unstable.size == 1 and unstable[0].real == pytest.approx(10.3127, rel=1e-4)


@pytest.mark.parametrize("name", NAMES)
def test_frequency_response_equals_printed_rational_function(name: str) -> None:
    spec = controllers.load_spec(name)
    sys = spec.system
    w = np.logspace(-2, 3, 40)
    num, den = np.asarray(spec.data["num"]), np.asarray(spec.data["den"])
    expected = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    got = np.array([sys(1j * x) for x in w]).ravel()
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_r15_high_frequency_gain() -> None:
    assert controllers.load("paper_r15").D.item() == pytest.approx(1.26 / -0.0001185)


def test_save_and_load_roundtrip(tmp_path) -> None:
    sys = controllers.load("paper_dpp4")
    path = controllers.save(sys, tmp_path / "mine.toml", description="copy")
    again = controllers.load(path)
    w = np.logspace(-1, 2, 10)
    np.testing.assert_allclose(
        [again(1j * x).item() for x in w], [sys(1j * x).item() for x in w], rtol=1e-12
    )


def test_zpk_format(tmp_path) -> None:
    path = tmp_path / "pid.toml"
    path.write_text("[zpk]\nzeros = [-1.0]\npoles = [0.0, [-2.0, 3.0]]\ngain = -5.0\n")
    sys = controllers.load(path)
    poles = np.sort_complex(np.linalg.eigvals(sys.A))
    np.testing.assert_allclose(poles, [-2 - 3j, -2 + 3j, 0], atol=1e-12)
    s = 0.7j
    assert sys(s).item() == pytest.approx(-5 * (s + 1) / (s * ((s + 2) ** 2 + 9)))


def test_zpk_repeated_complex_pair_is_a_double_pole(tmp_path) -> None:
    path = tmp_path / "double.toml"
    path.write_text("[zpk]\nzeros = []\npoles = [[-1.0, 2.0], [-1.0, 2.0]]\ngain = 1.0\n")
    poles = np.linalg.eigvals(controllers.load(path).A)
    # a defective double pole: its computed eigenvalues scatter by about sqrt(eps)
    np.testing.assert_allclose(poles.real, -1.0, atol=1e-6)
    np.testing.assert_allclose(np.sort(poles.imag), [-2.0, -2.0, 2.0, 2.0], atol=1e-6)


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (
            "[transfer_function]\nnum = [1, 2, 3]\nden = [1, 2]\n",
            ["transfer_function.num", "improper"],
        ),
        ("[transfer_function]\nnum = [1]\nden = [1, nan]\n", ["transfer_function.den", "finite"]),
        ("[transfer_function]\nnum = [1]\n", ["transfer_function.den", "missing"]),
        ("colour = 'red'\n[zpk]\nzeros=[]\npoles=[-1.0]\ngain=1.0\n", ["colour", "unknown key"]),
        (
            "[zpk]\nzeros=[]\npoles=[-1.0]\ngain=1.0\n[transfer_function]\nnum=[1]\nden=[1,1]\n",
            ["exactly one"],
        ),
        (
            "[state_space]\nA=[[1.0]]\nB=[[1.0],[2.0]]\nC=[[1.0]]\nD=[[0.0]]\n",
            ["state_space.B", "shape"],
        ),
        ("[zpk]\nzeros=[]\npoles=['x']\ngain=1.0\n", ["zpk.poles", "'x'"]),
        ("not toml [", ["not valid TOML"]),
        ("[zpk]\nzeros=[]\npoles=[[-1.0, 2.0], [-1.0, -2.0]]\ngain=1.0\n", ["zpk.poles", "once"]),
    ],
)
def test_malformed_files_give_one_line_errors(tmp_path, text: str, fragments: list[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        controllers.load(path)
    line = info.value.one_line()
    assert str(path) in line and "\n" not in line
    for fragment in fragments:
        assert fragment in line, line


def test_unknown_name_lists_available() -> None:
    with pytest.raises(InputError) as info:
        controllers.load("no_such_controller")
    assert "no_such_controller" in str(info.value) and "paper_r15" in str(info.value)


def test_misspelt_names_suggest_the_nearest() -> None:
    """Every named file (controllers, scenarios, campaigns, designs) is resolved in one place;
    a misspelt name gets the nearest names (a one-letter slip) before the list of all."""
    from sbtwb_sim.campaign.spec import load_campaign
    from sbtwb_sim.design.spec import load_spec as load_design
    from sbtwb_sim.sim.scenario import load_scenario

    cases = [
        (controllers.load, "paper_dpp", "did you mean paper_dpp3, paper_dpp4 or paper_dpp5?"),
        (load_scenario, "puhs", "did you mean push?"),
        (load_campaign, "paper_uncertanty", "did you mean paper_uncertainty?"),
        (load_design, "lqg_15", "did you mean lqg_15v?"),
    ]
    for load, name, hint in cases:
        with pytest.raises(InputError) as info:
            load(name)
        line = info.value.one_line()
        assert hint in line and "available:" in line and "\n" not in line, line
    with pytest.raises(InputError) as info:
        controllers.load("zzzz")
    assert "did you mean" not in str(info.value)  # nothing is near


def test_a_design_is_found_by_name() -> None:
    from sbtwb_sim.design.spec import load_spec as load_design
    from sbtwb_sim.paths import project_root

    assert load_design("lqg_15v").path == project_root() / "designs" / "lqg_15v.toml"
