"""The report of ``sbtwb identify --report DIR``.

- ``signals.png``: the measured readings and the identified model's (each window replayed from
  its fitted state) overlaid, against time: the gyro, the lateral accelerometer, the encoder
  angle (each window's offset removed) and, when logged, the current;
- ``parameters.md``: the fitted parameters with their 95 % intervals, the combinations the log
  determines, the correlation matrix and the whiteness tests;
- ``identify.rrd``: a Rerun recording of the same signals (``measured/...`` and ``model/...``
  on the ``log_time`` timeline).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..fileio import write_atomic
from ..plotting import save_png
from .fit import COMBINATIONS, Identification

__all__ = ["write_report"]

_LABELS = {
    "gyro": "gyro x [rad/s]",
    "accel_y": "accel y [m/s^2]",
    "encoder": "flywheel angle [rad]",
    "current": "current [A]",
}


def _signals(result: Identification) -> tuple[np.ndarray, dict, dict]:
    """Time [s] of the compared samples, and the measured and model signals by channel."""
    problem = result.problem
    assert problem is not None
    measured = problem.measured()
    times = problem.log.time_s[problem._idx[:, problem._m]]
    model = {}
    for name, r in result.residuals.items():
        meas = measured[name]
        if name == "encoder":
            meas = meas - meas.mean(axis=1, keepdims=True)
            measured[name] = meas
        model[name] = meas + r
    return times, measured, model


def _figure(result: Identification, path: Path) -> None:
    import matplotlib.pyplot as plt

    t, meas, model = _signals(result)
    names = [n for n in _LABELS if n in model]
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 2.2 * len(names)), sharex=True)
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        for w in range(t.shape[0]):
            ax.plot(t[w], meas[name][w], color="0.6", lw=0.6, label="measured" if w == 0 else None)
            ax.plot(t[w], model[name][w], color="C0", lw=0.8, label="model" if w == 0 else None)
        ax.set_ylabel(_LABELS[name])
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    fig.tight_layout()
    save_png(fig, path, dpi=110)


def _table(result: Identification) -> str:
    lines = ["# Identification", "", "| parameter | value | 95 % half-width |", "|---|---|---|"]
    for n in result.free:
        lines.append(f"| {n} | {result.values[n]:.6g} | {result.intervals[n]:.3g} |")
    for n in result.fixed:
        lines.append(f"| {n} | {result.values[n]:.6g} | held |")
    lines += ["", "| combination | value | 95 % half-width | meaning |", "|---|---|---|---|"]
    for k, v in result.combos.items():
        half = result.combo_intervals[k]
        lines.append(f"| {k} | {v:.6g} | {half:.3g} | {COMBINATIONS[k]} |")
    lines += ["", "Correlation:", "", "| | " + " | ".join(result.free) + " |"]
    lines.append("|---" * (len(result.free) + 1) + "|")
    for n, row in zip(result.free, result.correlation, strict=True):
        lines.append(f"| {n} | " + " | ".join(f"{v:+.2f}" for v in row) + " |")
    lines += ["", "| whiteness | Box-Pierce Q | p | white |", "|---|---|---|---|"]
    for k, w in result.whiteness.items():
        lines.append(f"| {k} | {w['q']:.1f} | {w['p']:.3g} | {w['white']} |")
    return "\n".join(lines) + "\n"


def _recording(result: Identification, path: Path) -> None:
    import rerun as rr

    t, meas, model = _signals(result)
    rec = rr.RecordingStream("sbtwb_identify")
    rec.save(str(path))
    times = t.ravel()
    order = np.argsort(times, kind="stable")
    for name in model:
        for root, values in (("measured", meas[name]), ("model", model[name])):
            rec.send_columns(
                f"{root}/{name}",
                indexes=[rr.TimeColumn("log_time", duration=times[order])],
                columns=rr.Scalars.columns(scalars=values.ravel()[order]),
            )
    rec.flush()


def write_report(result: Identification, folder: str | Path) -> list[Path]:
    """Write the report (module docstring) into ``folder`` (made when missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    png, table, rrd = folder / "signals.png", folder / "parameters.md", folder / "identify.rrd"
    _figure(result, png)
    write_atomic(table, _table(result))
    _recording(result, rrd)
    return [png, table, rrd]
