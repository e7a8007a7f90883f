"""Static properties of a recording: the scenario file, the controllers, the loop, the version.

Everything is logged static (no timeline) under ``/properties``:

- ``/properties/scenario``: the scenario file's text (``rr.TextDocument``, markdown) and its name
  and path (``rr.AnyValues``);
- ``/properties/run``: the loop rate, discretisation, physics step, supply, sensor model, duration
  and seed of the scenario's configuration (``rr.AnyValues``); ``/properties/configs/<label>`` the
  same for a run whose configuration differs from it (a sweep value);
- ``/properties/version``: ``sbtwb_sim.__version__`` and the Rerun and MuJoCo versions;
- ``/properties/controllers/<label>``: the controller's order and coefficients: its file from
  ``controllers/`` verbatim (the printed transfer function, zeros/poles/gain or matrices) and the
  state-space realisation the simulation discretises (``rr.TextDocument`` and ``rr.AnyValues``);
- ``/properties/results/<label>``: the run's summary (``RunResult.summary()``, ``rr.AnyValues``).
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from ..sim.config import SimConfig
from ..task.result import RunResult
from .naming import Entities

__all__ = [
    "controller_document",
    "log_controller",
    "log_result",
    "log_run_config",
    "log_scenario",
    "log_version",
]


#: Integer settings and figures (every other number is logged as a float).
_INT_KEYS = frozenset(
    {"physics_steps", "seed", "controller_order", "delay_samples", "sensor.encoder_ppr"}
)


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


def controller_document(
    name: str, system: Any = None, *, file: Path | None = None, text: str | None = None
) -> str:
    """Markdown describing a controller: its order, its file (the printed coefficients) and the
    state-space realisation the simulation discretises.

    Parameters
    ----------
    name : str
        The controller's name.
    system : control.StateSpace, optional
        The realisation (continuous time, input e [rad], output U [V]).
    file : Path, optional
        The controller file.
    text : str, optional
        That file's content, shown verbatim.
    """
    lines = [f"# Controller {name}", ""]
    if system is not None:
        lines.append(f"Order: {system.nstates} states (continuous time, e [rad] -> U [V]).")
    if text is not None:
        lines += ["", f"## File `{file}`", "", "```toml", text.rstrip(), "```"]
    if system is not None:
        lines += ["", "## State-space realisation", "", "```"]
        for key in ("A", "B", "C", "D"):
            lines.append(_matrix_text(key, getattr(system, key)))
        lines += ["```"]
    return "\n".join(lines) + "\n"


def controller_file(name: str) -> Path | None:
    """The file of a controller from ``controllers/``: ``name`` without a run suffix
    (``@sweep=value``, ``#2``), if such a file exists."""
    from ..paths import controllers_dir

    base = name.split("@", 1)[0].split("#", 1)[0].strip()
    if not base or any(c in base for c in "/\\"):
        return None
    path = controllers_dir() / f"{base}.toml"
    return path if path.is_file() else None


def _file_values(text: str) -> dict[str, Any]:
    """The numeric arrays of a controller file's format table (``transfer_function.num``, ...)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return {}
    values: dict[str, Any] = {}
    for form in ("transfer_function", "zpk", "state_space"):
        table = data.get(form)
        if not isinstance(table, dict):
            continue
        values["form"] = form
        for key, value in table.items():
            try:
                array = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                array = None
            if array is not None and array.ndim == 1:
                values[f"{form}.{key}"] = array
            else:  # a matrix, or roots as [re, im] pairs: JSON text, under its own name
                values[f"{form}.{key}.json"] = json.dumps(value)
    return values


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
    rec : rerun.RecordingStream
        Where to log.
    label : str
        The run's label.
    name : str
        The controller's (run's) name.
    order : int
        Its number of states.
    controller : control.StateSpace or ControllerSpec, optional
        What the run used. Without it, the controller file ``name`` is loaded (slower).
    """
    system = spec = None
    if controller is not None and hasattr(controller, "system") and hasattr(controller, "path"):
        spec = controller
        system = spec.system
    elif controller is not None:
        system = controller
    file = Path(spec.path) if spec is not None else controller_file(name)
    if system is None and file is not None:
        from ..controllers import load_spec
        from ..errors import InputError

        try:
            system = load_spec(file).system
        except InputError:
            system = None
    text = None
    if file is not None:
        try:
            text = file.read_text(encoding="utf-8")
        except OSError:
            file = None
    path = f"{Entities.CONTROLLERS}/{label}"
    document = rr.TextDocument(
        controller_document(name, system, file=file, text=text), media_type=rr.MediaType.MARKDOWN
    )
    values: dict[str, Any] = {"name": name, "order": int(order), "file": str(file or "")}
    if text is not None:
        values.update(_file_values(text))
    if system is not None:
        for key in ("A", "B", "C", "D"):
            matrix = np.atleast_2d(np.asarray(getattr(system, key), dtype=np.float64))
            values[f"ss.{key}"] = json.dumps(matrix.tolist())
    rec.log(path, document, rr.AnyValues(**values), static=True)
    return path


def log_scenario(rec: rr.RecordingStream, scenario: Any) -> str:
    """Log the scenario file's text and identity at ``/properties/scenario``."""
    name = str(getattr(scenario, "name", "") or "scenario")
    source = getattr(scenario, "path", None)
    text = getattr(scenario, "text", None)
    if text is None and source is not None:
        try:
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


def _typed(key: str, value: Any) -> Any:
    """``value`` with one Arrow type per key, whatever the run (Rerun requires it per component
    name): integers for the integer settings, floats for every other number (None -> NaN, an
    unlimited supply -> inf), JSON text for lists and tables."""
    if isinstance(value, bool | str):
        return value
    if value is None:
        return math.inf if key.endswith("supply_v") else math.nan
    if key in _INT_KEYS:
        return int(value)
    if isinstance(value, int | float | np.integer | np.floating):
        return float(value)
    return json.dumps(_plain(value))


def _config_values(config: SimConfig) -> dict[str, Any]:
    """The settings of a run, the loop's among the task's in the scenario file's order (the
    driver's current limit, a ``[bike]`` key, is not one of them)."""
    values = asdict(config) if is_dataclass(config) else dict(vars(config))
    flat: dict[str, Any] = {}
    for key, value in values.items():
        if key == "loop":
            flat.update({k: v for k, v in value.items() if k != "current_limit_a"})
        else:
            flat[key] = value
    sensor = flat.pop("sensor", {}) or {}
    out = {key: _typed(key, value) for key, value in flat.items()}
    for key, value in sensor.items():
        out[f"sensor.{key}"] = _typed(f"sensor.{key}", value)
    return out


def log_run_config(
    rec: rr.RecordingStream, config: SimConfig | None, path: str = Entities.RUN
) -> str:
    """Log a configuration's settings (loop rate [Hz], ...) as ``rr.AnyValues`` at ``path``."""
    if config is None:
        return path
    values = _config_values(config)
    values["loop_period_s"] = 1.0 / float(config.loop.loop_rate_hz)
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
    """Log a run's summary figures at ``/properties/results/<label>`` (``rr.AnyValues``).

    A missing figure (no settling, no fall) is NaN.
    """
    items = {
        **result.summary(),
        "seed": result.seed,
        "controller_order": result.controller_order,
        "fall_time_s": result.fall_time_s,
        **(extra or {}),
    }
    values = {key: _typed(key, value) for key, value in items.items()}
    path = f"{Entities.RESULTS}/{label}"
    rec.log(path, rr.AnyValues(**values), static=True)
    return path
