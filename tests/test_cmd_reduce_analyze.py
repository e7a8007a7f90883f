"""``sbtwb reduce`` and ``sbtwb analyze``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.reduction import METHODS, reduce


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_reduce_json_and_save_roundtrip(tmp_path, capsys) -> None:
    path = tmp_path / "bt4.toml"
    code, out, _ = _run(
        capsys,
        "reduce",
        "paper_r15",
        "--method",
        "balanced",
        "--order",
        "4",
        "--json",
        "--save",
        str(path),
    )
    assert code == 0
    rec = json.loads(out)
    assert rec["order"] == 4 and len(rec["poles"]) == 4 and len(rec["den"]) == 5
    assert rec["n_unstable"] == 3 and rec["indices"]
    loaded = controllers.load(path)
    direct = reduce(controllers.load("paper_r15"), 4, method="balanced")
    for w in (0.05, 1.0, 30.0):
        assert complex(loaded(1j * w)) == pytest.approx(complex(direct(1j * w)), rel=1e-9)
    # the printed coefficients describe the same system
    s = 2.0j
    tf = np.polyval(rec["num"], s) / np.polyval(rec["den"], s)
    assert tf == pytest.approx(complex(direct(s)), rel=1e-8)


def test_reduce_text_lists_everything(capsys) -> None:
    code, out, _ = _run(capsys, "reduce", "paper_r15", "--order", "3")
    assert code == 0
    for word in ("poles:", "zeros:", "gain:", "D:", "num:", "den:", "unstable part", "kept"):
        assert word in out


def test_reduce_bad_inputs_exit_2_and_write_nothing(tmp_path, capsys) -> None:
    path = tmp_path / "x.toml"
    for argv in (
        ["reduce", "paper_r15", "--order", "2", "--save", str(path)],
        ["reduce", "paper_r15", "--order", "4", "--method", "nope", "--save", str(path)],
        ["reduce", "no_such_controller", "--order", "4"],
        ["reduce", "paper_r15", "--order", "4", "--save", str(tmp_path / "missing" / "x.toml")],
        ["reduce", "paper_r15", "--order", "3", "--band", "2", "--save", str(path)],
    ):
        code, _, err = _run(capsys, *argv)
        assert code == 2 and err.count("\n") == 1, argv
    assert not path.exists()


def test_reduce_help_names_every_method(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["reduce", "--help"])
    out = capsys.readouterr().out
    for method in METHODS:
        assert method in out


def test_analyze_json(capsys) -> None:
    code, out, _ = _run(capsys, "analyze", "paper_r15", "--json")
    assert code == 0
    rec = json.loads(out)
    assert rec["verdict"]["label"] == "stable"
    assert len(rec["verdict"]["hidden_modes"]) == 1
    assert rec["margins"]["defined"] and rec["margins"]["nyquist"]["consistent"]
    assert rec["response"]["settling_time_s"] is not None
    code, out, _ = _run(capsys, "analyze", "paper_dpp3", "--json")
    assert json.loads(out)["verdict"]["label"] == "unstable"


def test_analyze_text_and_params(tmp_path, capsys) -> None:
    code, default_out, _ = _run(capsys, "analyze", "paper_dpp4")
    assert code == 0 and "verdict: STABLE" in default_out and "hidden mode" in default_out
    bike = tmp_path / "bike.toml"
    bike.write_text("[bike]\nm1 = 14.0\nh1 = 0.25\n", encoding="utf-8")
    code, out, _ = _run(capsys, "analyze", "paper_dpp4", "--params", str(bike), "--json")
    assert code == 0
    rec = json.loads(out)
    assert rec["params"] == str(bike)
    code, base, _ = _run(capsys, "analyze", "paper_dpp4", "--json")
    assert json.loads(base)["verdict"]["poles"] != rec["verdict"]["poles"]


def test_analyze_bad_inputs(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[bike]\nm1 = -1.0\n", encoding="utf-8")
    for argv in (
        ["analyze", "nope"],
        ["analyze", "paper_dpp4", "--params", str(bad)],
        ["analyze", "paper_dpp4", "--duration", "0"],
    ):
        code, _, err = _run(capsys, *argv)
        assert code == 2 and err.count("\n") == 1, argv
