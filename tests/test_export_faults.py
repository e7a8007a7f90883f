"""The exported C controller where a user can trip: its own clamp in the loop, a foreign ``.c``,
non-finite measurements, rates outside the loop's range and coefficients that lose a pole.

The non-finite behaviour is checked by a C program compiled with ``cc`` and run; its expected
values come from the behaviour ``docs/export.md`` defines, not from the Python side.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.export import CompiledController, c_source, compiler, realize
from sbtwb_sim.export.build import CFLAGS

needs_cc = pytest.mark.skipif(
    compiler() is None, reason="no C compiler (cc) on this machine: the C export is not compiled"
)
STRICT = (*CFLAGS, "-Werror")


def _export(tmp: Path, name: str, form: str, precision: str, supply_v: float = 15.0) -> Path:
    """Write the 1 kHz export of a controller into its own folder; return the path of IDENT.c."""
    r = realize(controllers.load(name), 1000.0, form)
    src = c_source(r, name, precision=precision, supply_v=supply_v)
    out = tmp / f"{name}_{form}_{precision}"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{src.ident}.h").write_text(src.header, encoding="utf-8")
    (out / f"{src.ident}.c").write_text(src.source, encoding="utf-8")
    return out / f"{src.ident}.c"


# --- the code's own clamp in the loop ---------------------------------------------------------


def _run_json(argv: list[str], capsys) -> tuple[list[dict], list[str]]:
    assert main(argv) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out)["runs"], captured.err.strip().splitlines()


@needs_cc
def test_a_5v_export_in_a_15v_scenario_never_applies_more_than_5v(tmp_path: Path, capsys) -> None:
    """The loop runs what the microcontroller would: IDENT_step never returns more than
    IDENT_SUPPLY_V, whatever the scenario's supply; the run says so in one line."""
    out = tmp_path / "c5"
    argv = ["export", "paper_dpp4", "--rate", "1000", "--supply-v", "5", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    c_path = str(out / "paper_dpp4.c")
    (run,), err = _run_json(["run", "initial_tilt_15v", "--json", "--controller-c", c_path], capsys)
    assert run["max_abs_voltage_v"] <= 5.0
    assert run["max_abs_voltage_v"] == pytest.approx(5.0)  # it does push against the clamp
    assert run["saturated_fraction"] > 0.0
    notes = [line for line in err if "clamps to" in line]
    assert len(notes) == 1 and c_path in notes[0] and "5 V" in notes[0]


@needs_cc
def test_a_15v_export_on_an_unlimited_supply_never_applies_more_than_15v(
    tmp_path: Path, capsys
) -> None:
    """paper_initial_tilt has no supply limit (the Python controller goes far beyond 15 V)."""
    out = tmp_path / "c15"
    assert main(["export", "paper_dpp4", "--rate", "1000", "--out", str(out)]) == 0
    capsys.readouterr()
    argv = ["run", "paper_initial_tilt", "--json", "--controller", "paper_dpp4"]
    runs, _ = _run_json([*argv, "--controller-c", str(out / "paper_dpp4.c")], capsys)
    python, c = runs
    assert python["max_abs_voltage_v"] > 15.0  # the scenario itself does not clamp
    assert c["max_abs_voltage_v"] <= 15.0


@needs_cc
def test_compiled_step_holds_the_loops_bounds_inside_its_own_clamp(tmp_path: Path) -> None:
    """The seam's step(y, lo, hi) with bounds wider than IDENT_SUPPLY_V returns at most it;
    bounds wholly outside it are moved onto it (lo <= hi kept)."""
    c = CompiledController(_export(tmp_path, "paper_dpp4", "ss", "float32", 5.0), flags=STRICT)
    assert c.step((0.5,), -15.0, 15.0)[1] == -5.0  # D < 0: a large error drives u far negative
    c.reset()
    assert c.step((-0.5,), -15.0, 15.0)[1] == 5.0
    c.reset()
    assert c.step((-0.5,), 7.0, 20.0)[1] == 5.0


# --- a .c file that export did not write -------------------------------------------------------


@needs_cc
def test_a_c_file_export_did_not_write_beside_its_header_is_one_line_naming_it(
    tmp_path: Path, capsys
) -> None:
    out = tmp_path / "c"
    assert main(["export", "paper_dpp4", "--rate", "1000", "--out", str(out)]) == 0
    foreign = out / "paper_dpp4.c"
    foreign.write_text("float paper_dpp4_gain(float x)\n{\n    return 2.0f * x;\n}\n")
    capsys.readouterr()
    assert main(["run", "initial_tilt_15v", "--controller-c", str(foreign)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert str(foreign) in err[0] and "paper_dpp4_reset" in err[0]
    assert "Traceback" not in err[0] and "AttributeError" not in err[0]


# --- two --controller-c files of the same name -------------------------------------------------


@needs_cc
def test_two_controller_c_files_of_the_same_name_get_distinct_labels(
    tmp_path: Path, capsys
) -> None:
    """As --controller does: the second is ``#2``."""
    for sub, supply in (("a", "15"), ("b", "12")):
        argv = ["export", "paper_dpp4", "--rate", "1000", "--supply-v", supply]
        assert main([*argv, "--out", str(tmp_path / sub)]) == 0
    capsys.readouterr()
    argv = ["run", "initial_tilt_15v", "--json"]
    for sub in ("a", "b"):
        argv += ["--controller-c", str(tmp_path / sub / "paper_dpp4.c")]
    runs, _ = _run_json(argv, capsys)
    assert [r["controller"] for r in runs] == ["paper_dpp4 (C)", "paper_dpp4 (C)#2"]


# --- non-finite measurements, in C ------------------------------------------------------------

_NONFINITE_MAIN = r"""
#include <stdio.h>
#include <string.h>
#include "IDENT.h"

static IDENT_real signal(int k)
{
    /* an error that drives the output through the clamp and back */
    return (IDENT_real) (0.004 * ((k / 40) % 2 ? 1.0 : -1.0) + 0.0001 * k);
}

int main(void)
{
    IDENT_state a, b, before;
    IDENT_real m[IDENT_N_INPUTS], bad[3];
    volatile IDENT_real zero = 0;
    IDENT_real last = 0, ua, ub, r;
    int k, i, w, fails = 0;
    unsigned int refused = 0;
    bad[0] = zero / zero; /* NaN */
    bad[1] = 1 / zero;    /* +inf */
    bad[2] = -1 / zero;   /* -inf */
    IDENT_reset(&a);
    IDENT_reset(&b);
    for (i = 0; i < IDENT_N_INPUTS; ++i) {
        m[i] = 0;
    }
    for (w = 0; w < 3; ++w) { /* at rest: the held output is 0 */
        m[0] = bad[w];
        if (IDENT_step(&a, m) != 0 || a.rejected != (unsigned) (w + 1)) {
            ++fails;
        }
    }
    IDENT_reset(&a);
    if (a.rejected != 0u) {
        ++fails;
    }
    for (k = 0; k < 400; ++k) {
        if (k % 37 == 5) { /* a bad sample before this good one, at every input in turn */
            for (w = 0; w < 3; ++w) {
                for (i = 0; i < IDENT_N_INPUTS; ++i) {
                    m[i] = signal(k);
                }
                m[k % IDENT_N_INPUTS] = bad[w];
                memcpy(&before, &a, sizeof a);
                r = IDENT_step(&a, m);
                ++refused;
                if (r != last || memcmp(before.x, a.x, sizeof a.x) != 0 || a.rejected != refused) {
                    ++fails;
                }
                /* a narrower bound of this sample clamps the held output */
                r = IDENT_step_bounded(&a, m, (IDENT_real) -1, (IDENT_real) 1);
                ++refused;
                if (r != (last > 1 ? 1 : (last < -1 ? -1 : last))) {
                    ++fails;
                }
            }
        }
        for (i = 0; i < IDENT_N_INPUTS; ++i) {
            m[i] = signal(k);
        }
        ua = IDENT_step(&a, m);
        ub = IDENT_step(&b, m);
        if (ua != ub || memcmp(a.x, b.x, sizeof a.x) != 0) { /* the state went on untouched */
            ++fails;
        }
        last = ua;
    }
    if (b.rejected != 0u) {
        ++fails;
    }
    printf("%d %u %g\n", fails, a.rejected, (double) last);
    return fails != 0;
}
"""


@needs_cc
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("form", ["ss", "sos"])
def test_a_non_finite_measurement_holds_the_output_and_leaves_the_state(
    form: str, precision: str, tmp_path: Path
) -> None:
    """NaN, +inf, -inf: the sample is refused (state untouched, s->rejected counts it), the
    last output is returned (clamped to this sample's bounds), and the next finite samples give
    exactly what a run without the bad samples gives. Compiled with cc and run."""
    _check_nonfinite_in_c(_export(tmp_path, "paper_dpp4", form, precision))


_TWO_INPUTS = """\
name = "pd-lag"
inputs = ["tilt", "tilt_rate"]
[state_space]
A = [[-20.0]]
B = [[20.0, 0.0]]
C = [[-300.0]]
D = [[-900.0, -40.0]]
"""


@needs_cc
def test_a_non_finite_measurement_at_any_input_of_two_is_refused(tmp_path: Path) -> None:
    """The same, with the bad value at either input of a two-measurement state space."""
    path = tmp_path / "pd.toml"
    path.write_text(_TWO_INPUTS)
    src = c_source(realize(controllers.load(path), 1000.0), "pd-lag", precision="float32")
    (tmp_path / "pd_lag.h").write_text(src.header)
    (tmp_path / "pd_lag.c").write_text(src.source)
    _check_nonfinite_in_c(tmp_path / "pd_lag.c")


def _check_nonfinite_in_c(c_path: Path) -> None:
    """Compile :data:`_NONFINITE_MAIN` against an export and run it: no check fails."""
    main_c = c_path.parent / "main.c"
    main_c.write_text(_NONFINITE_MAIN.replace("IDENT", c_path.stem), encoding="utf-8")
    exe = c_path.parent / "nonfinite"
    cmd = [compiler(), *STRICT, "-o", str(exe), str(main_c), str(c_path), "-lm"]
    subprocess.run(cmd, check=True, timeout=60, capture_output=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=False)
    fails, rejected, last = proc.stdout.split()
    assert proc.returncode == 0 and fails == "0", proc.stdout
    assert int(rejected) == 11 * 3 * 2  # 11 bad spots (k % 37 == 5 below 400), 3 kinds, twice
    assert abs(float(last)) > 0.0


@needs_cc
def test_the_loop_seam_reports_refused_samples(tmp_path: Path) -> None:
    """The C code holds its output; the seam's command is NaN, so the loop stops the run as it
    stops one of the library's controller on a non-finite measurement."""
    c = CompiledController(_export(tmp_path, "paper_dpp4", "ss", "float32"), flags=STRICT)
    first = c.step((0.001,), -15.0, 15.0)[1]
    command, applied = c.step((float("nan"),), -15.0, 15.0)
    assert np.isnan(command) and applied == first
    command, applied = c.step((float("inf"),), -15.0, 15.0)
    assert np.isnan(command) and applied == first and c.rejected == 2
    c.reset()
    assert c.rejected == 0


# --- the rate and the rounded poles -----------------------------------------------------------


@pytest.mark.parametrize("rate", ["1e12", "100001", "0.5"])
def test_export_refuses_a_rate_outside_the_loops_range(rate: str, tmp_path: Path, capsys) -> None:
    """The loop runs 1 Hz to 100 kHz (a scenario's loop_rate_hz); so does the export."""
    out = tmp_path / "o"
    assert main(["export", "paper_dpp4", "--rate", rate, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rate" in err[0] and "100000" in err[0], err
    assert not out.exists()
    with pytest.raises(InputError):
        realize(controllers.load("paper_dpp4"), float(rate))


def test_export_accepts_the_loops_fastest_rate(tmp_path: Path, capsys) -> None:
    assert main(["export", "paper_dpp4", "--rate", "100000", "--out", str(tmp_path / "o")]) == 0


_DOUBLE_LAG = 'name = "double-lag"\n[transfer_function]\nnum = [1.0]\nden = [1.0, 0.1, 0.0025]\n'
"""1 / (s + 0.05)^2: a double real pole with a 20 s time constant."""


def test_export_refuses_coefficients_that_round_a_pole_onto_one(tmp_path: Path, capsys) -> None:
    """At 100 kHz the double pole sits at z = exp(-5e-7); in float32 the section's a1 = -2 z
    and a2 = z^2 move it by ~sqrt(6e-8) >> 5e-7: the section no longer has that pole.

    The expectation is numpy's own float32 rounding of the exact section (an IEEE computation)
    and the refusal the issue asks for; float64 keeps the pole and is accepted."""
    path = tmp_path / "lag2.toml"
    path.write_text(_DOUBLE_LAG)
    p = np.exp(-0.05 / 1e5)
    q = np.roots(np.array([1.0, -2 * p, p * p]).astype(np.float32).astype(float))
    assert np.max(np.abs(q - p)) >= 0.9 * (1 - p)  # the rounded section loses the pole
    argv = ["export", str(path), "--rate", "100000", "--form", "sos", "--anti-windup", "none"]
    out = tmp_path / "o"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--precision" in err[0] and "pole" in err[0], err
    assert not out.exists()
    assert main([*argv, "--precision", "float64", "--out", str(out)]) == 0


@pytest.mark.parametrize(
    "name", sorted(p.stem for p in (Path(__file__).parents[1] / "controllers").glob("*.toml"))
)
def test_every_shipped_controller_exports_at_1khz_in_float32(name: str, tmp_path: Path) -> None:
    """The default export (state space, float32, 1 kHz) keeps every pole of every controller."""
    c_source(realize(controllers.load(name), 1000.0), name, precision="float32")
