"""``sbtwb paper``: the report, its figures and results, and the claim checks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.formatting import fmt
from sbtwb_sim.paper import PRINTED, check_claims, evaluate
from sbtwb_sim.paper.build import VARIANTS
from sbtwb_sim.paper.table2 import compare
from sbtwb_sim.plant import linear_plant
from sbtwb_sim.reduction import METHODS


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> tuple[Path, list[str], dict]:
    out = tmp_path_factory.mktemp("paper") / "report"
    lines: list[str] = []
    import contextlib
    import io

    from sbtwb_sim.paper import sensitivity

    buf, stdout = io.StringIO(), io.StringIO()
    with (
        contextlib.redirect_stderr(buf),
        contextlib.redirect_stdout(stdout),
        pytest.MonkeyPatch.context() as mp,
    ):
        mp.setattr(sensitivity, "START_ORDERS", 24)  # the command's 200, cut for the suite
        code = main(["paper", "--out", str(out)])
    assert code == 0
    assert stdout.getvalue() == ""  # progress goes to stderr, like every command's
    lines = buf.getvalue().splitlines()
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return out, lines, results


def test_files_and_progress(paper_run) -> None:
    out, lines, results = paper_run
    assert (out / "report.md").is_file()
    for name in results["figures"].values():
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert set(results["figures"]) >= {"fig5", "fig6", "fig8", "fig9", "bode_printed"}
    steps = [line for line in lines if line.startswith("[")]
    assert len(steps) == 9 and steps[-1].startswith("[9/9]")
    assert not list(out.glob(".*"))  # no temporary files left behind
    assert not list(out.parent.glob(".*"))  # nor the staging folder beside it
    from sbtwb_sim.fileio import umask

    for path in out.iterdir():  # the mode open() gives: 0644 under umask 022, not mkstemp's 0600
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask(), path.name


def test_step3_sections(paper_run) -> None:
    out, _, results = paper_run
    st = results["step3_start_order"]
    assert st["m"] == 24
    for key in (
        "first_pick_frequency",
        "order4_stable_fraction",
        "order5_stable_fraction",
        "order4_mujoco_balance_fraction",
        "order5_mujoco_balance_fraction",
    ):
        assert key in st
    assert sum(st["first_pick_frequency"].values()) == pytest.approx(1.0)
    assert results["front_variant"]["method"] == "dpp-front"
    co = results["coordinate_invariance"]
    assert co["seeds"] == list(range(20)) and co["n_unstable"] == [3] * 20
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Step 3: the starting order" in report
    assert fmt(st["order4_stable_fraction"] * 100, 3) in report
    assert "nothing is sorted or tuned" in report
    # DPP is invariant under orthogonal coordinates (theory), so every seed gives eq. (7)'s result
    for r in (4, 5):
        assert co[f"order{r}_unchanged_fraction"] == 1.0
    assert "given_coordinates" in co and co["given_coordinates"]["coordinates"] == "given"
    rank = results["dpp_ranking"]
    assert rank["coordinates"] == "hessenberg" and len(rank["start_poles"]) == 12
    assert len(rank["given_coordinates"]["start_poles"]) == 12
    assert "controller-Hessenberg form" in report
    assert "In the caller's coordinates" in report


def test_computed_dpp_against_table_ii(paper_run) -> None:
    """The paper's Table II (the independent source): DPP at 3, 4, 5 within 5 %."""
    _, _, results = paper_run
    comps = {(c["printed"], c["computed"]): c for c in results["table2"]}
    for r in (3, 4, 5):
        comp = comps[(f"paper_dpp{r}", f"dpp:{r}")]
        assert comp["available"] and comp["all_within"], r


def test_every_controller_twice(paper_run) -> None:
    _, _, results = paper_run
    ctrl = results["controllers"]
    for name in PRINTED:
        ev = ctrl[f"printed:{name}"]
        assert ev["available"] and ev["verdict"]["label"] in {"stable", "unstable", "marginal"}
    for method in METHODS:
        for order in (3, 4, 5):
            ev = ctrl[f"{method}:{order}"]
            if ev["available"]:
                assert ev["controller"]["order"] == order
                assert ev["response"]["peak_abs_voltage_v"] > 0
            else:  # never skipped silently: the reason is recorded and reported
                assert ev["error"]
                assert ev["error"] in (paper_run[0] / "report.md").read_text(encoding="utf-8")


# What the paper says of each printed controller in the initial-tilt test (Section V.C): R15 and
# the 4th-order DPP balance the bike (Figs. 5, 6), the 3rd-order DPP does not (Fig. 6), nor does
# the balanced-truncation R_rb (Fig. 8).
PAPER_SAYS = {"paper_r15": True, "paper_dpp4": True, "paper_dpp3": False, "paper_bt4": False}


def _unstable_poles_by_python_control(name: str) -> int:
    """Closed-loop poles with Re > 1e-6 max|p| of python-control's own feedback interconnection.

    Independent of this project's loop assembly and verdict; the band keeps the hidden root at
    ~1e-15 (plant zero / controller pole at s = 0) out of the count.
    """
    import control

    loop = control.feedback(control.series(controllers.load(name), linear_plant()), 1, sign=-1)
    poles = np.linalg.eigvals(np.asarray(loop.A))
    return int(np.count_nonzero(poles.real > 1e-6 * np.max(np.abs(poles))))


def test_results_agree_with_the_paper_and_python_control(paper_run) -> None:
    """The verdicts in results.json against two independent sources: the paper's statements and
    the closed-loop poles of python-control's feedback interconnection."""
    _, _, results = paper_run
    for name, paper_stable in PAPER_SAYS.items():
        label = results["controllers"][f"printed:{name}"]["verdict"]["label"]
        assert label == ("stable" if paper_stable else "unstable"), name
        assert (_unstable_poles_by_python_control(name) == 0) is paper_stable, name
    assert results["theta0_rad"] == pytest.approx(math.pi / 180)


def test_report_numbers_come_from_results(paper_run) -> None:
    out, _, results = paper_run
    report = (out / "report.md").read_text(encoding="utf-8")
    r15 = results["controllers"]["printed:paper_r15"]
    assert fmt(r15["response"]["peak_abs_voltage_v"]) in report
    assert fmt(r15["margins"]["delay_margin_s"]) in report
    for claim in results["claims"]:
        assert claim["id"] in report
        for v in claim["variants"]:
            assert v["status"] in {"reproduced", "not reproduced", "cannot be evaluated"}
            assert v["detail"] in report


def test_table2_printed_side_is_the_file(paper_run) -> None:
    _, _, results = paper_run
    for comp in results["table2"]:
        spec = controllers.load_spec(comp["printed"])
        den = np.asarray(spec.data["den"], dtype=float)
        num = np.asarray(spec.data["num"], dtype=float)
        lead = den[0]
        printed_den = [r["printed"] for r in comp["rows"] if r["poly"] == "den"]
        printed_num = [r["printed"] for r in comp["rows"] if r["poly"] == "num"]
        np.testing.assert_allclose(printed_den[-den.size :], den / lead, rtol=1e-12)
        np.testing.assert_allclose(printed_num[-num.size :], num / lead, rtol=1e-12)
        # the paper's round-off (e.g. 3.797e-10 next to 3.62e4) is flagged, not judged
        for r in comp["rows"]:
            if r["numerical_zero"]:
                assert r["rel_dev"] is None


def test_compare_identity_and_numerical_zeros() -> None:
    spec = controllers.load_spec("paper_dpp5")
    comp = compare(spec, spec.system, "same", None)
    assert comp.available and comp.all_within
    assert comp.max_rel_dev is not None and comp.max_rel_dev < 1e-6
    zeros = [r for r in comp.rows if r["numerical_zero"]]
    assert {r["power"] for r in zeros} == {0, 1} and all(r["poly"] == "den" for r in zeros)


def test_claims_follow_the_evaluations() -> None:
    """Swap the 4th- and 3rd-order roles: the stability claim must flip to not reproduced."""
    plant = linear_plant()
    evs = {}
    for name in (
        "paper_r15",
        "paper_dpp5",
        "paper_dpp4",
        "paper_dpp3",
        "paper_bt4",
        "paper_schur4",
    ):
        evs[f"printed:{name}"] = evaluate(
            plant,
            controllers.load(name),
            key=f"printed:{name}",
            label=name,
            kind="printed",
            method="x",
            order=0,
            duration_s=3.0,
        )
    normal = {c.id: c for c in check_claims(evs, {"printed": VARIANTS["printed"]})}
    assert normal["C2"].status == "reproduced" and normal["C6"].status == "reproduced"
    swapped = dict(VARIANTS["printed"], dpp4="printed:paper_dpp3", dpp3="printed:paper_dpp4")
    flipped = {c.id: c for c in check_claims(evs, {"printed": swapped})}
    assert flipped["C2"].status == "not reproduced"
    assert flipped["C6"].status == "not reproduced"
    missing = evaluate(
        plant,
        None,
        key="dpp:4",
        label="dpp 4",
        kind="computed",
        method="dpp",
        order=4,
        error="cannot",
    )
    evs["dpp:4"] = missing
    gone = {c.id: c for c in check_claims(evs, {"computed": dict(swapped, dpp4="dpp:4")})}
    assert gone["C2"].status == "cannot be evaluated"


def test_unwritable_out_is_one_line_error(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["paper", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err


def test_response_figure_draws_each_curve_in_its_own_line_style(monkeypatch, tmp_path) -> None:
    """Two identical responses (R15 and DPP5 in Fig. 5) must both show: no two of up to four
    curves share a line style (issue: every curve was solid)."""
    from types import SimpleNamespace

    import numpy as np

    import sbtwb_sim.paper.figures as figures

    drawn = {}
    monkeypatch.setattr(figures, "save_png", lambda fig, path, dpi: drawn.setdefault("fig", fig))
    t = np.linspace(0.0, 1.0, 11)
    same = SimpleNamespace(time_s=t, tilt_rad=np.exp(-t) * 0.01)
    evals = [
        SimpleNamespace(label=name, response=same, verdict=SimpleNamespace(label="stable"))
        for name in ("R15", "DPP5", "DPP4", "DPP3")
    ]
    figures.response_figure(tmp_path / "f.png", "Fig. 5", evals)  # type: ignore[arg-type]
    lines = drawn["fig"].axes[0].get_lines()
    curves = [ln for ln in lines if ln.get_label().endswith("(stable)")]
    assert len(curves) == 4
    assert len({ln.get_linestyle() for ln in curves}) == 4
