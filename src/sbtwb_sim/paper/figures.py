"""The report's figures as PNG (matplotlib, Agg backend), written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import siso_response
from ..plotting import pyplot, save_png
from .evaluate import Evaluation

__all__ = ["bode_figure", "response_figure"]

_STYLES = ["-", "--", "-.", ":"]
"""Line styles, one per curve in turn, so that a curve drawn over an identical one (R15 and DPP5
in Fig. 5) still shows the one below through its gaps."""


def curve_style(i: int) -> tuple[str, float]:
    """The line style and width [pt] of the ``i``-th curve of a response figure.

    Each of four consecutive curves has its own style (solid, dashed, dash-dot, dotted), and the
    earlier curve of two with the same style is the wider one; the colours follow matplotlib's
    cycle, as before.
    """
    return _STYLES[i % len(_STYLES)], 2.2 if i < len(_STYLES) else 1.4


_DPI = 110
"""Resolution of the paper's figures [dots per inch]."""


def response_figure(
    path: str | Path,
    title: str,
    evaluations: list[Evaluation],
    *,
    ylim_deg: float | None = None,
) -> Path:
    """theta(t) [deg] of the paper's initial-tilt test for each available controller.

    With ``ylim_deg`` the axis is clipped to ``+-ylim_deg``: diverging responses leave the
    frame (their legend entry says so).
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    for i, ev in enumerate(e for e in evaluations if e.response is not None):
        r = ev.response
        assert r is not None and ev.verdict is not None
        with np.errstate(over="ignore", invalid="ignore"):
            y = np.degrees(r.tilt_rad)
        if ylim_deg is not None:
            y = np.where(np.abs(y) > 50 * ylim_deg, np.nan, y)
        label = f"{ev.label} ({ev.verdict.label})"
        style, width = curve_style(i)
        ax.plot(r.time_s, y, style, lw=width, label=label)
    missing = [e for e in evaluations if e.response is None]
    spans = [float(e.response.time_s[-1]) for e in evaluations if e.response is not None]
    if spans:
        ax.set_xlim(0.0, max(spans))
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tilt theta [deg]")
    if ylim_deg is not None:
        ax.set_ylim(-ylim_deg, ylim_deg)
        title += " (curves leaving the frame diverge)"
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    if missing:
        ax.text(
            0.99,
            0.02,
            "not producible: " + ", ".join(e.label for e in missing),
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.3",
        )
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return save_png(fig, Path(path), dpi=_DPI)


def bode_figure(
    path: str | Path,
    title: str,
    full: Evaluation,
    others: list[Evaluation],
    *,
    omega: np.ndarray | None = None,
) -> Path:
    """Bode magnitude [dB] and phase [deg] of the full controller against reduced ones."""
    plt = pyplot()
    w = np.geomspace(1e-2, 1e4, 800) if omega is None else omega
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True)
    for i, ev in enumerate([full, *[e for e in others if e.system is not None]]):
        assert ev.system is not None
        g = siso_response(ev.system, w)
        style = "-" if i == 0 else _STYLES[1 + (i // 10) % (len(_STYLES) - 1)]
        lw = 2.4 if i == 0 else 1.2
        ax_m.semilogx(w, 20 * np.log10(np.abs(g)), style, lw=lw, label=ev.label)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(g))), style, lw=lw, label=ev.label)
    ax_m.set_ylabel("|R(jw)| [dB]")
    ax_p.set_ylabel("arg R(jw) [deg]")
    ax_p.set_xlabel("angular frequency w [rad/s]")
    ax_m.set_title(title)
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return save_png(fig, Path(path), dpi=_DPI)
