"""The ``steer`` model's lean-steer eigenvalues against the Whipple benchmark: pairing, verdict,
table and root-locus figure.

At each forward speed the MuJoCo side (:func:`sbtwb_sim.validation.steer.mujoco_eigenvalues`, four
eigenvalues of the linearised ``steer`` model) is set beside the benchmark's
(:func:`sbtwb_sim.bicycle.benchmark.eigenvalues`). Each MuJoCo eigenvalue is paired with one
benchmark partner by the assignment that minimises the summed error
(:func:`scipy.optimize.linear_sum_assignment`), so that the order in which an eigensolver returns
them does not matter. The error of a pair is

    |lambda_mujoco - lambda_benchmark| / max(|lambda_benchmark|, 1 s^-1),

relative for a fast root, absolute (in 1/s) for one near zero, such as the capsize root near its
crossing. The weave and capsize speeds of the MuJoCo side are found by the same bracketed root
finder as the benchmark's (:func:`sbtwb_sim.bicycle.speeds.crossing_speed`), on the compared speeds
plus two points :data:`WINDOW` either side of the benchmark's crossing (so that a short
``speeds`` list still brackets it), refined to :data:`SPEED_XTOL_M_S`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..bicycle.benchmark import BenchmarkBicycle, capsize_speed, eigenvalues, weave_speed
from ..bicycle.speeds import Mode, crossing_speed

__all__ = [
    "ACCEPT_REL",
    "DEFAULT_SPEEDS_M_S",
    "SPEED_XTOL_M_S",
    "WINDOW",
    "compare_steer",
    "match_eigenvalues",
    "pair_error",
    "root_locus_png",
    "steer_table",
]

ACCEPT_REL = 0.02
"""Largest accepted error of an eigenvalue (see :func:`pair_error`) and relative error of the
weave and capsize speeds [-]."""

DEFAULT_SPEEDS_M_S: tuple[float, ...] = tuple(0.5 * i for i in range(21))
"""The compared forward speeds: every 0.5 m/s from 0 to 10 m/s [m/s]."""

SPEED_XTOL_M_S = 1e-5
"""Brent's tolerance on the MuJoCo side's weave and capsize speeds [m/s]."""

WINDOW = 0.1
"""The relative distance of the two extra bracketing speeds from the benchmark's crossing [-]."""

EigenvalueFunction = Callable[[BenchmarkBicycle, float], np.ndarray]


def _mujoco_default() -> EigenvalueFunction:
    """The ``steer`` model's eigenvalues (imported only when needed: it loads MuJoCo)."""
    from .steer import mujoco_eigenvalues

    return mujoco_eigenvalues


def pair_error(got: complex, reference: complex) -> float:
    """``|got - reference| / max(|reference|, 1 s^-1)`` [-]."""
    return float(abs(got - reference) / max(abs(reference), 1.0))


def match_eigenvalues(mujoco: Sequence[complex], benchmark: Sequence[complex]) -> np.ndarray:
    """The MuJoCo eigenvalues reordered so that entry i is the partner of ``benchmark[i]``.

    Parameters
    ----------
    mujoco, benchmark : sequences of complex, the same length
        The two sets [1/s].

    Returns
    -------
    ndarray of complex
        ``mujoco`` permuted by the assignment of least summed :func:`pair_error`.
    """
    got = np.asarray(mujoco, dtype=complex).ravel()
    ref = np.asarray(benchmark, dtype=complex).ravel()
    if got.shape != ref.shape:
        raise ValueError(f"{got.size} MuJoCo eigenvalues against {ref.size} of the benchmark")
    cost = np.abs(ref[:, None] - got[None, :]) / np.maximum(np.abs(ref), 1.0)[:, None]
    rows, cols = linear_sum_assignment(cost)
    return got[cols[np.argsort(rows)]]


def _pairs(values: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in values]


def _compare_speed(bicycle: BenchmarkBicycle, v: float, mujoco: np.ndarray) -> dict[str, Any]:
    """One speed's entry: both sets as ``[re, im]`` pairs (MuJoCo's in its partners' order)."""
    reference = eigenvalues(bicycle, v)
    matched = match_eigenvalues(mujoco, reference)
    errors = [pair_error(a, b) for a, b in zip(matched, reference, strict=True)]
    return {
        "speed_m_s": float(v),
        "mujoco_eigenvalues": _pairs(matched),
        "benchmark_eigenvalues": _pairs(reference),
        "errors": errors,
        "ok": bool(max(errors) <= ACCEPT_REL),
    }


def _speed_entry(mujoco: float | None, benchmark: float | None) -> dict[str, Any]:
    """A crossing speed on both sides, its relative error and verdict (no crossing on both is
    agreement; on one side only, failure)."""
    if mujoco is None or benchmark is None:
        return {"mujoco": mujoco, "benchmark": benchmark, "rel_error": None,
                "ok": mujoco is None and benchmark is None}  # fmt: skip
    error = abs(mujoco - benchmark) / abs(benchmark)
    return {"mujoco": mujoco, "benchmark": benchmark, "rel_error": error,
            "ok": bool(error <= ACCEPT_REL)}  # fmt: skip


def _mujoco_crossing(
    mode: Mode, reference: float | None, eig: Callable[[float], np.ndarray], known: dict
) -> float | None:
    """The MuJoCo side's crossing on the compared speeds plus the window round ``reference``."""
    grid = set(known)
    if reference is not None:
        grid |= {reference * (1.0 - WINDOW), reference * (1.0 + WINDOW)}
    return crossing_speed(eig, mode, sorted(grid), xtol=SPEED_XTOL_M_S, known=known)


def compare_steer(
    bicycle: BenchmarkBicycle,
    speeds: Sequence[float] = DEFAULT_SPEEDS_M_S,
    *,
    mujoco_eigenvalues: EigenvalueFunction | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """MuJoCo's eigenvalues and crossing speeds against the benchmark's.

    Parameters
    ----------
    bicycle : BenchmarkBicycle
        The parameter set both sides are built from.
    speeds : sequence of float
        Forward speeds [m/s].
    mujoco_eigenvalues : callable, optional
        ``f(bicycle, speed_m_s)`` -> 4 complex [1/s]; default the ``steer`` model's.
    progress : callable, optional
        Called with one line per MuJoCo linearisation.

    Returns
    -------
    dict
        ``speeds`` (per speed: ``speed_m_s``, ``mujoco_eigenvalues`` and
        ``benchmark_eigenvalues`` as ``[re, im]`` lists, MuJoCo's in its partners' order,
        ``errors``, ``ok``), ``weave_speed_m_s`` and ``capsize_speed_m_s`` (``mujoco``,
        ``benchmark``, ``rel_error``, ``ok``), ``acceptance``, ``ok``.
    """
    fn = mujoco_eigenvalues or _mujoco_default()
    say = progress or (lambda line: None)

    def eig(v: float) -> np.ndarray:
        say(f"linearising the steer model at {v:.6g} m/s")
        return np.asarray(fn(bicycle, float(v)), dtype=complex)

    known = {float(v): eig(float(v)) for v in speeds}
    rows = [_compare_speed(bicycle, v, known[v]) for v in known]
    boundaries = {}
    for mode, reference in (("weave", weave_speed(bicycle)), ("capsize", capsize_speed(bicycle))):
        found = _mujoco_crossing(mode, reference, eig, known)  # type: ignore[arg-type]
        boundaries[f"{mode}_speed_m_s"] = _speed_entry(found, reference)
    ok = all(r["ok"] for r in rows) and all(b["ok"] for b in boundaries.values())
    return {"speeds": rows, **boundaries, "acceptance": ACCEPT_REL, "ok": bool(ok)}


def _complex_text(pair: Sequence[float]) -> str:
    re, im = pair
    return f"{re:+.5f}" if im == 0.0 else f"{re:+.5f}{im:+.5f}j"


def steer_table(result: dict[str, Any]) -> str:
    """The comparison as text: one line per eigenvalue pair, the crossing speeds, the verdict."""
    lines = [
        "The steer model's lean-steer eigenvalues [1/s] vs the Whipple benchmark (Meijaard et al. "
        "2007); error |dl| / max(|l|, 1/s)",
        "",
        f"{'v [m/s]':>7}  {'benchmark':>22}  {'MuJoCo':>22}  {'error':>9}  ok",
    ]
    for row in result["speeds"]:
        pairs = zip(row["benchmark_eigenvalues"], row["mujoco_eigenvalues"], row["errors"],
                    strict=True)  # fmt: skip
        for ref, got, error in pairs:
            lines.append(
                f"{row['speed_m_s']:>7.2f}  {_complex_text(ref):>22}  {_complex_text(got):>22}  "
                f"{error:>9.2e}  {'yes' if error <= result['acceptance'] else 'NO'}"
            )
    lines.append("")
    for key, name in (("weave_speed_m_s", "weave"), ("capsize_speed_m_s", "capsize")):
        entry = result[key]
        shown = {
            k: "none" if entry[k] is None else f"{entry[k]:.6f}" for k in ("mujoco", "benchmark")
        }
        error = "" if entry["rel_error"] is None else f", error {entry['rel_error']:.2e}"
        lines.append(
            f"{name} speed [m/s]: MuJoCo {shown['mujoco']}, benchmark {shown['benchmark']}"
            f"{error}  {'yes' if entry['ok'] else 'NO'}"
        )
    verdict = "PASS" if result["ok"] else "FAIL"
    lines.append(f"{verdict}: every eigenvalue and both speeds within {result['acceptance']:.0%}")
    return "\n".join(lines)


def root_locus_png(result: dict[str, Any], bicycle: BenchmarkBicycle, path: str | Path) -> Path:
    """The real and imaginary parts of the eigenvalues against speed: the benchmark as fine dots
    (400 speeds over the compared range), MuJoCo's as circles over them, the benchmark's weave
    (dashed) and capsize (dotted) speeds as vertical lines; written to ``path``."""
    from ..plotting import pyplot, save_png

    plt = pyplot()
    compared = [row["speed_m_s"] for row in result["speeds"]]
    fine = np.linspace(min(compared), max(max(compared), min(compared) + 1e-3), 400)
    curves = np.array([eigenvalues(bicycle, v) for v in fine])
    values = np.array(
        [[complex(*p) for p in row["mujoco_eigenvalues"]] for row in result["speeds"]]
    )
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7.0, 6.0))
    for part, ax, label in ((np.real, axes[0], "Re"), (np.imag, axes[1], "Im")):
        ax.plot(np.repeat(fine, 4), part(curves).ravel(), ".", color="0.55", markersize=1.5,
                label="benchmark (Meijaard et al. 2007)")  # fmt: skip
        ax.plot(np.repeat(compared, 4), part(values).ravel(), "o", mfc="none", color="C3",
                label="MuJoCo steer model")  # fmt: skip
        ax.axhline(0.0, color="0.2", linewidth=0.6)
        for key, style in (("weave_speed_m_s", "--"), ("capsize_speed_m_s", ":")):
            if result[key]["benchmark"] is not None:
                ax.axvline(result[key]["benchmark"], color="0.4", linestyle=style, linewidth=0.8)
        ax.set_ylabel(f"{label}(lambda) [1/s]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[1].set_xlabel("forward speed v [m/s]")
    axes[0].set_title("Lean-steer eigenvalues against speed")
    fig.tight_layout()
    return save_png(fig, path, dpi=120)
