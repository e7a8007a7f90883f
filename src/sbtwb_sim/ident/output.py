"""What ``sbtwb identify`` writes: ``params.toml`` (the project's parameter format plus the
intervals) and the JSON document.

``params.toml``::

    [bike]                  every BikeParameters key (the identified bicycle; loads with --params)
    [intervals]             KEY = [low, high]: the 95 % interval of each bike key the fit moved
    [combinations]          NAME = value: the combinations the log determines (fit.COMBINATIONS)
    [combination_intervals] NAME = [low, high]
    [sensors]               gyro_bias_rad_s, accel_bias_y_m_s2, accel_bias_z_m_s2, delay_s
    [identification]        log, windows, window_s, fixed, fits (every whiteness test passed)

The bike keys' intervals come from the fit's covariance by the delta method (``h1`` from ``B``,
``I1`` from ``A``, ``B`` and ``I2`` together).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ..fileio import write_atomic
from .fit import Identification
from .model import SCALES, realise

__all__ = ["bike_intervals", "params_document", "result_json", "write_params"]

_SENSORS = {
    "gyro_bias": "gyro_bias_rad_s",
    "accel_bias_y": "accel_bias_y_m_s2",
    "accel_bias_z": "accel_bias_z_m_s2",
    "delay": "delay_s",
}
_MOVED = ("m1", "h1", "I1", "I2", "Km", "Ke", "R", "b_v", "tau_c")


def bike_intervals(result: Identification, prior: Any) -> dict[str, tuple[float, float]]:
    """95 % intervals of the bike keys the fit moves (module docstring)."""
    names = [n for n in result.free if n not in _SENSORS]
    index = [result.free.index(n) for n in names]
    cov = result.covariance[np.ix_(index, index)]
    base = realise(prior, result.values).to_dict()
    grads = np.zeros((len(_MOVED), len(names)))
    for j, name in enumerate(names):
        step = 1e-6 * max(abs(result.values[name]), 1e-9)
        moved = dict(result.values)
        moved[name] += step
        other = realise(prior, moved).to_dict()
        grads[:, j] = [(other.get(k, 0.0) - base.get(k, 0.0)) / step for k in _MOVED]
    # the covariance is in the optimiser's variables: per variable, SI = variable x scale
    scale = np.array([SCALES.get(n, result.scale[n]) for n in names])
    var = np.einsum("ij,jk,ik->i", grads * scale, cov, grads * scale)
    out = {}
    for k, v in zip(_MOVED, var, strict=True):
        half = 1.959964 * math.sqrt(max(float(v), 0.0))
        out[k] = (base.get(k, 0.0) - half, base.get(k, 0.0) + half)
    return out


def params_document(result: Identification, prior: Any, log_path: str) -> dict[str, Any]:
    """The ``params.toml`` document (module docstring)."""
    bike = {k: float(v) for k, v in vars(result.bike).items()}
    intervals = {k: [lo, hi] for k, (lo, hi) in bike_intervals(result, prior).items()}
    combos = {k: float(v) for k, v in result.combos.items()}
    combo_iv = {
        k: [v - result.combo_intervals[k], v + result.combo_intervals[k]] for k, v in combos.items()
    }
    sensors = {_SENSORS[k]: float(result.values[k]) for k in _SENSORS}
    return {
        "bike": bike,
        "intervals": intervals,
        "combinations": combos,
        "combination_intervals": combo_iv,
        "sensors": sensors,
        "identification": {
            "log": log_path,
            "windows": result.windows,
            "window_s": result.window_s,
            "fixed": list(result.fixed),
            "fits": result.fits,
        },
    }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def result_json(result: Identification, prior: Any, log_path: str) -> dict[str, Any]:
    """The ``--json`` document: the params document, the fitted values with their 95 %
    half-widths, the correlation matrix, the whiteness tests, the noise levels, the time."""
    doc = params_document(result, prior, log_path)
    doc["fitted"] = {
        n: {"value": result.values[n], "half_width_95": _finite(result.intervals[n])}
        for n in result.free
    }
    doc["correlation"] = {
        "names": list(result.free),
        "matrix": [[_finite(v) for v in row] for row in result.correlation],
    }
    doc["whiteness"] = result.whiteness
    doc["noise"] = result.sigma
    doc["seconds"] = result.seconds
    doc["cpu_seconds"] = result.cpu_seconds
    return doc


def write_params(result: Identification, prior: Any, log_path: str, path: str | Path) -> Path:
    """Write ``params.toml`` (module docstring), atomically."""
    doc = params_document(result, prior, log_path)
    head = (
        "# Identified by 'sbtwb identify' (docs/identify.md). [bike] loads with --params;\n"
        "# [intervals] are 95 % intervals, [combinations] what the log determines.\n"
    )
    return write_atomic(path, head + tomli_w.dumps(doc))
