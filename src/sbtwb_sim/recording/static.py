"""Static properties of a recording: the scenario file, the controllers, the loop, the version.

Everything is logged static (no timeline) under ``/properties``:

- ``/properties/scenario``: the scenario file's text (``rr.TextDocument``, markdown) and its name
  and path (``rr.AnyValues``);
- ``/properties/run``: the loop rate, discretisation, physics step, supply, sensor model, duration
  and seed of the (first) configuration (``rr.AnyValues``);
- ``/properties/version``: ``sbtwb_sim.__version__`` and the Rerun and MuJoCo versions;
- ``/properties/controllers/<label>``: the controller's order and coefficients: the printed
  transfer function, zeros/poles/gain or state-space matrices of its file, and the state-space
  realisation the simulation discretises (``rr.TextDocument`` and ``rr.AnyValues``);
- ``/properties/results/<label>``: the run's summary (``RunResult.summary()``, ``rr.AnyValues``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from typing import Any

import numpy as np
import rerun as rr

from ..sim.config import SimConfig
from ..sim.result import RunResult
from .naming import Entities

__all__ = [
    "controller_document",
    "log_controller",
    "log_result",
    "log_run_config",
    "log_scenario",
    "log_version",
]


#: Integer figures of a run's summary (the others are logged as floats).
_INT_KEYS = frozenset({"physics_steps", "seed", "controller_order"})


def _fmt(value: float) -> str:
    return f"{value:.10g}"


def _matrix_text(name: str, matrix: np.ndarray) -> str:
    matrix = np.atleast_2d(np.asarray(matrix, dtype=np.float64))
    rows = ["  [" + ", ".join(_fmt(v) for v in row) + "]" for row in matrix]
    return f"{name} ({matrix.shape[0]}x{matrix.shape[1]}) =\n" + "\n".join(rows)


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, complex):
        return [value.real, value.imag]
    return value


def controller_document(name: str, system: Any = None, spec: Any = None) -> str:
    """Markdown describing a controller: order, printed coefficients, realisation.

    Parameters
    ----------
    name : str
        The controller's name.
    system : control.StateSpace, optional
        The realisation the simulation runs (continuous time).
    spec : sbtwb_sim.controllers.ControllerSpec, optional
        The parsed controller file (form, printed data, path).
    """
    lines = [f"# Controller {name}", ""]
    if system is None and spec is not None:
        system = spec.system
    if system is not None:
        lines.append(
            f"Order: {system.nstates} states (continuous time, input e [rad], output U [V])."
        )
    if spec is not None:
        lines += ["", f"File: `{spec.path}`", "", spec.description or "", ""]
        if spec.source:
            lines += [f"Source: {spec.source}", ""]
        lines += [f"## Printed coefficients ({spec.form})", "", "```"]
        for key, value in spec.data.items():
            lines.append(f"{key} = {json.dumps(_plain(value))}")
        lines += ["```", ""]
    if system is not None:
        lines += ["## State-space realisation", "", "```"]
        for key in ("A", "B", "C", "D"):
            lines.append(_matrix_text(key, getattr(system, key)))
        lines += ["```"]
    return "\n".join(lines) + "\n"


def _find_spec(name: str) -> Any:
    from ..controllers import load_spec
    from ..errors import InputError

    try:
        return load_spec(name)
    except (InputError, OSError):
        return None


def log_controller(
    rec: rr.RecordingStream,
    label: str,
    name: str,
    order: int,
    controller: Any = None,
) -> str:
    """Log one controller's properties at ``/properties/controllers/<label>``.

    Parameters
    ----------
    controller : control.StateSpace or ControllerSpec, optional
        What the run used; if None, the controller file ``name`` is looked up (a name that is no
        file gives a document with the order only).
    """
    spec = system = None
    if controller is None:
        spec = _find_spec(name)
    elif hasattr(controller, "form") and hasattr(controller, "system"):
        spec = controller
    else:
        system = controller
    if system is None and spec is not None:
        system = spec.system
    path = f"{Entities.CONTROLLERS}/{label}"
    rec.log(
        path,
        rr.TextDocument(controller_document(name, system, spec), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    values: dict[str, Any] = {"name": name, "order": int(order)}
    if spec is not None:
        values["form"] = spec.form
        values["file"] = str(spec.path)
        for key, value in spec.data.items():
            array = np.asarray(_plain(value), dtype=np.float64) if key != "zeros" else None
            if array is not None and array.ndim == 1:
                values[f"{spec.form}.{key}"] = array
            else:
                values[f"{spec.form}.{key}"] = json.dumps(_plain(value))
    if system is not None:
        for key in ("A", "B", "C", "D"):
            matrix = np.atleast_2d(np.asarray(getattr(system, key), dtype=np.float64))
            values[f"ss.{key}"] = json.dumps(matrix.tolist())
    rec.log(path, rr.AnyValues(**values), static=True)
    return path


def log_scenario(rec: rr.RecordingStream, scenario: Any) -> str:
    """Log the scenario file's text and identity at ``/properties/scenario``."""
    name = str(getattr(scenario, "name", "") or "scenario")
    source = getattr(scenario, "path", None)
    text = getattr(scenario, "text", None)
    if text is None and source is not None:
        try:
            from pathlib import Path

            text = Path(source).read_text(encoding="utf-8")
        except OSError:
            text = None
    body = f"# Scenario {name}\n\n"
    if source is not None:
        body += f"File: `{source}`\n\n"
    body += f"```toml\n{text.rstrip()}\n```\n" if text else "(no scenario file text)\n"
    rec.log(Entities.SCENARIO, rr.TextDocument(body, media_type=rr.MediaType.MARKDOWN), static=True)
    rec.log(
        Entities.SCENARIO,
        rr.AnyValues(name=name, path=str(source) if source is not None else ""),
        static=True,
    )
    return Entities.SCENARIO


def _config_values(config: SimConfig) -> dict[str, Any]:
    values = asdict(config) if is_dataclass(config) else dict(vars(config))
    sensor = values.pop("sensor", {}) or {}
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key in ("pushes", "winds", "loads"):
            out[key] = json.dumps(_plain(value))
        elif value is None:
            out[key] = "none"
        else:
            out[key] = value
    for key, value in sensor.items():
        out[f"sensor.{key}"] = value
    return out


def log_run_config(
    rec: rr.RecordingStream, config: SimConfig | None, path: str = Entities.RUN
) -> str:
    """Log a configuration's settings (loop rate [Hz], ...) as ``rr.AnyValues`` at ``path``."""
    if config is None:
        return path
    values = _config_values(config)
    values["loop_period_s"] = 1.0 / float(config.loop_rate_hz)
    rec.log(path, rr.AnyValues(**values), static=True)
    return path


def log_version(rec: rr.RecordingStream) -> str:
    """Log the project's version (and Rerun's and MuJoCo's) at ``/properties/version``."""
    import mujoco

    from .. import __version__

    rec.log(
        Entities.VERSION,
        rr.AnyValues(sbtwb_sim=__version__, rerun_sdk=rr.__version__, mujoco=mujoco.__version__),
        static=True,
    )
    rec.log(
        Entities.VERSION,
        rr.TextDocument(
            f"sbtwb-sim {__version__}, rerun-sdk {rr.__version__}, mujoco {mujoco.__version__}"
        ),
        static=True,
    )
    return Entities.VERSION


def log_result(
    rec: rr.RecordingStream,
    label: str,
    result: RunResult,
    *,
    extra: Mapping[str, Any] | None = None,
) -> str:
    """Log a run's summary figures at ``/properties/results/<label>`` (``rr.AnyValues``)."""
    values: dict[str, Any] = {}
    items = {
        **result.summary(),
        "seed": result.seed,
        "controller_order": result.controller_order,
        **(extra or {}),
    }
    for key, value in items.items():
        if value is None:
            values[key] = "none"
        elif isinstance(value, bool | str):
            values[key] = value
        elif key in _INT_KEYS:
            values[key] = int(value)
        elif isinstance(value, int | float | np.integer | np.floating):
            # One Arrow type per component name (Rerun requires it): every other number a float.
            number = float(value)
            values[key] = number if math.isfinite(number) else str(number)
        else:
            values[key] = str(value)
    values["fall_time_s"] = "none" if result.fall_time_s is None else float(result.fall_time_s)
    path = f"{Entities.RESULTS}/{label}"
    rec.log(path, rr.AnyValues(**values), static=True)
    return path
