"""Write runs into one Rerun recording (``.rrd``), headless, safely.

The recording goes to a temporary file next to the target (``.<name>.<random>.part``) and is
renamed onto it when closed, so that a failed write never leaves a half-written file behind. Runs
are logged as soon as they are added (:meth:`RecordingWriter.add`), so when the user presses
Ctrl-C the runs already finished are in the file; the caller adds the interrupted run's partial
result, and closing on ``KeyboardInterrupt`` (or ``SimulationInterrupted``) still flushes,
writes the footer and renames: the recording opens and holds everything up to the interruption.
"""

from __future__ import annotations

import os
import shutil
import socket
import sys
import tempfile
import uuid
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import rerun as rr

from ..errors import InputError
from ..fileio import commit, new_temp_file
from ..physics.hinge import load_model
from ..sim.config import SimConfig
from ..task.result import RunResult
from . import static
from .blueprint import default_blueprint
from .events import log_events
from .geometry import (
    body_archetypes,
    body_geometry,
    flywheel_body,
    frame_body,
    log_body_geometry,
    log_world_geometry,
    tilt_anchor,
)
from .naming import Entities, color_of, make_labels, safe_part
from .ride import log_ride
from .scene import (
    FrameInfo,
    layout_for,
    log_disturbance_arrows,
    log_name_tag,
    log_payload,
    log_poses,
)
from .series import log_series

__all__ = [
    "APPLICATION_ID",
    "SPAWN_FLUSH_TIMEOUT_S",
    "RecordingWriter",
    "check_viewer",
    "check_writable",
    "write_recording",
]

#: The Rerun application id of every recording (the viewer keys blueprints by it).
APPLICATION_ID = "sbtwb_sim"

#: With ``spawn``, the longest wait [s] for the viewer to take the data when the recording is
#: closed; past it the file is still written and a warning says the viewer was not reached.
SPAWN_FLUSH_TIMEOUT_S = 10.0

DISPLAY_TIMEOUT_S = 1.0
"""How long the display check waits for the display server to accept a connection [s]."""


def check_viewer(key: str = "spawn", environ: Any = None) -> None:
    """Check that a Rerun viewer can be spawned here, before any simulation.

    A viewer needs the ``rerun`` executable on ``PATH`` (``pip install rerun-sdk`` puts it next
    to the Python of the environment) and, on Linux and the BSDs, a display (``DISPLAY`` or
    ``WAYLAND_DISPLAY``) whose server accepts a connection (the X server's socket, or the
    Wayland socket). Without them the spawned viewer dies at once and the SDK retries for
    tens of seconds; so this fails first, with one line.

    Parameters
    ----------
    key : str
        The name the error gives the argument (a command passes or translates its option).
    environ : mapping, optional
        The environment (default ``os.environ``); for tests.

    Raises
    ------
    InputError
        No display or no viewer executable; the message says what to do instead.
    """
    env = os.environ if environ is None else environ
    later = "write the recording with `path` alone and open it later with `rerun PATH`"
    needs_display = sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd"))
    if needs_display and not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        raise InputError(
            f"no display for the Rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset); {later}",
            key=key,
        )
    if shutil.which("rerun", path=env.get("PATH")) is None:
        raise InputError(
            f"the Rerun viewer executable 'rerun' is not on PATH (activate the environment "
            f"that has rerun-sdk); or {later}",
            key=key,
        )
    unreachable = _unreachable_display(env) if needs_display else None
    if unreachable is not None:
        raise InputError(f"{unreachable}, so the Rerun viewer cannot open; {later}", key=key)


def _connects(family: int, address: Any) -> bool:
    """Whether a stream socket connects to ``address`` within :data:`DISPLAY_TIMEOUT_S`."""
    try:
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.settimeout(DISPLAY_TIMEOUT_S)
            sock.connect(address)
        return True
    except OSError:
        return False


def _x11_reachable(display: str) -> bool:
    """Whether the X server of ``display`` (``[host]:N[.screen]``) accepts a connection: its
    Unix socket ``/tmp/.X11-unix/XN`` (or the abstract one), else TCP port 6000 + N."""
    host, _, rest = display.rpartition(":")
    number = rest.split(".")[0]
    if not number.isdigit():
        return False
    if host in ("", "unix") or host.startswith("/"):
        path = f"/tmp/.X11-unix/X{number}"
        unix = getattr(socket, "AF_UNIX", None)
        return unix is not None and (_connects(unix, path) or _connects(unix, "\0" + path))
    return _connects(socket.AF_INET, (host, 6000 + int(number)))


def _wayland_reachable(env: Any) -> bool:
    """Whether the Wayland socket ``WAYLAND_DISPLAY`` (in ``XDG_RUNTIME_DIR`` unless absolute)
    accepts a connection."""
    name = env.get("WAYLAND_DISPLAY", "")
    path = name if name.startswith("/") else os.path.join(env.get("XDG_RUNTIME_DIR", ""), name)
    unix = getattr(socket, "AF_UNIX", None)
    return unix is not None and _connects(unix, path)


def _unreachable_display(env: Any) -> str | None:
    """Why no display given by ``env`` can be reached (None when one can)."""
    tried = []
    if env.get("DISPLAY"):
        if _x11_reachable(env["DISPLAY"]):
            return None
        tried.append(f"DISPLAY = {env['DISPLAY']!r}")
    if env.get("WAYLAND_DISPLAY"):
        if _wayland_reachable(env):
            return None
        tried.append(f"WAYLAND_DISPLAY = {env['WAYLAND_DISPLAY']!r}")
    return f"the display ({' and '.join(tried)}) does not answer" if tried else None


def check_writable(path: str | Path, key: str = "path") -> None:
    """Check that a recording can be written at ``path``, before any simulation.

    Raises
    ------
    InputError
        The name does not end in ``.rrd``, the path is a folder, its folder does not exist or
        cannot be written, or an existing file there is read-only (one line naming ``key``
        and the path).
    """
    target = Path(path)
    if target.suffix.lower() != ".rrd":
        raise InputError("a recording's file name must end in .rrd", key=key, value=str(path))
    if target.is_dir():
        raise InputError("is a folder, not a file", key=key, value=str(path))
    folder = target.parent if str(target.parent) else Path(".")
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{str(folder)!r} is a file, not a folder", key=key, value=str(path))
    if not folder.is_dir():
        raise InputError(f"folder {str(folder)!r} does not exist", key=key, value=str(path))
    try:
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".probe", delete=True)
        probe.close()
    except OSError as exc:
        raise InputError(
            f"cannot write in folder {str(folder)!r} ({exc.strerror})", key=key, value=str(path)
        ) from None
    if target.exists() and not os.access(target, os.W_OK):
        raise InputError("the file exists and is read-only", key=key, value=str(path))


def _interruption(exc: BaseException | None) -> bool:
    if isinstance(exc, KeyboardInterrupt):
        return True
    return type(exc).__name__ == "SimulationInterrupted"


def _was_interrupted(result: RunResult) -> bool:
    """A partial run: ``RunResult.interrupted``, or its outcome event's ``data["interrupted"]``."""
    if getattr(result, "interrupted", False):
        return True
    return any(e.kind == "outcome" and e.data.get("interrupted") for e in result.events)


def _scenario_config(scenario: Any) -> SimConfig | None:
    """The scenario's base configuration (``scenario.config``), if it has one."""
    config = getattr(scenario, "config", None)
    return config if isinstance(config, SimConfig) else None


class RecordingWriter:
    """One ``.rrd`` recording of a scenario's runs, written as they come.

    Parameters
    ----------
    path : str or Path
        The recording's file (``*.rrd``); checked with :func:`check_writable`.
    scenario : sbtwb_sim.sim.scenario.Scenario or similar
        Its ``name``, ``path``, ``text`` (the file's content) and ``config`` (the base
        configuration) are read when present.
    spawn : bool
        Also stream to a Rerun viewer spawned for the purpose (the file is written either way).
    model : mujoco.MjModel, optional
        The model whose geoms make the 3D scene of every run that brings none of its own
        (default: ``sbtwb_sim.physics.hinge.load_model()``).
    expected_runs : int, optional
        How many runs will be added (places the 3D camera); default: as many as are added first.
    application_id : str
        Rerun application id.

    Examples
    --------
    >>> with RecordingWriter("out.rrd", scenario) as rec:  # doctest: +SKIP
    ...     for result in results:
    ...         rec.add(result)
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Any,
        *,
        spawn: bool = False,
        model: Any = None,
        expected_runs: int | None = None,
        application_id: str = APPLICATION_ID,
    ) -> None:
        check_writable(path)
        self.path = Path(path)
        self.scenario = scenario
        self.model = model if model is not None else load_model()
        self.expected_runs = expected_runs
        self.spawn = spawn
        self.labels: list[str] = []
        self.entities: set[str] = set()
        self._geometry_cache: dict[tuple[Any, ...], Any] = {}
        self._models: list[Any] = []  # keeps each cached model alive (the cache keys by id)
        self._layout = None
        self._world_shapes: dict[str, Any] = {}
        self._offsets: list[np.ndarray] = []
        self._blueprint_sent = False
        self._closed = False
        if spawn:
            check_viewer()
        self._tmp = new_temp_file(self.path, suffix=".part")
        self._rr = rr
        self.rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        sinks: list[Any] = [rr.FileSink(str(self._tmp))]
        try:
            if spawn:
                try:
                    rr.spawn(connect=False, recording=self.rec)
                except RuntimeError as exc:
                    first = str(exc).strip().splitlines()[0] if str(exc).strip() else "failed"
                    raise InputError(
                        f"cannot start the Rerun viewer ({first})", key="spawn"
                    ) from None
                sinks.append(rr.GrpcSink())
            self.rec.set_sinks(*sinks)
            name = str(getattr(scenario, "name", "") or self.path.stem)
            self.rec.send_recording_name(f"sbtwb {name}")
            self.rec.log(Entities.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            self.entities.add(static.log_scenario(self.rec, scenario))
            self.entities.add(static.log_version(self.rec))
            config = _scenario_config(scenario)
            if config is not None:
                self.entities.add(static.log_run_config(self.rec, config))
        except BaseException:
            self.abort()
            raise

    # -- runs -------------------------------------------------------------------------------

    def _geometry(self, body_names: Sequence[str], model: Any) -> tuple[Any, ...]:
        """``(shapes, frame info, flywheel body, prebuilt archetypes)`` of ``model``'s bodies."""
        key = (id(model), *body_names)
        if key not in self._geometry_cache:
            self._models.append(model)
            shapes = body_geometry(model, body_names)
            frame = frame_body(model, body_names)
            info = None
            if frame is not None and frame in body_names:
                info = FrameInfo(frame, *tilt_anchor(model, frame))
            flywheel = flywheel_body(model)
            prebuilt = body_archetypes(shapes, flywheel=flywheel)
            self._geometry_cache[key] = (shapes, info, flywheel, prebuilt)
        return self._geometry_cache[key]

    def _place(self, result: RunResult, shapes: dict[str, Any]) -> None:
        """The scene's layout from the first run with poses, and the blueprint once it exists."""
        if self._layout is None:
            pos = np.asarray(result.body_pos_m, dtype=np.float64)
            quat = np.asarray(result.body_quat_wxyz, dtype=np.float64)
            if len(result.time_s):
                self._layout = layout_for(shapes, result.body_names, pos[0], quat[0])
                self._world_shapes = shapes
        if not self._blueprint_sent and self._layout is not None:
            runs = self.expected_runs or 1
            self.rec.send_blueprint(default_blueprint(self._layout, runs))
            self._blueprint_sent = True

    def _log_bicycle(
        self,
        result: RunResult,
        index: int,
        label: str,
        display: str,
        color: tuple[int, int, int],
        geometry: tuple[Any, ...],
        config: SimConfig | None,
    ) -> None:
        """Run ``index``'s bicycle in 3D: poses, name tag, geoms, disturbance arrows, payload."""
        rec = self.rec
        shapes, frame, flywheel, prebuilt = geometry
        assert self._layout is not None
        offset = self._layout.offset(index, self.expected_runs or 1)
        self._offsets.append(offset)
        drawn = {*shapes, flywheel, frame.body if frame is not None else None}
        posed = [b for b in result.body_names if b in drawn]
        self.entities.update(log_poses(rec, result, label, offset, posed))
        self.entities.add(log_name_tag(rec, label, display, color, self._layout.height_m))
        self.entities.update(
            log_body_geometry(
                rec,
                Entities.world(label),
                shapes,
                flywheel=flywheel,
                entity_of=lambda body: Entities.body(label, body),
                prebuilt=prebuilt,
            )
        )
        if frame is not None:
            for path in (
                log_disturbance_arrows(rec, result, label, frame, color, config=config),
                log_payload(rec, result, label, frame, color, config=config),
            ):
                if path is not None:
                    self.entities.add(path)

    def _log_properties(
        self,
        result: RunResult,
        label: str,
        controller: Any,
        interrupted: bool,
        config: SimConfig | None,
    ) -> None:
        """The run's controller, result and (when it differs from the scenario's) configuration."""
        rec = self.rec
        self.entities.add(
            static.log_controller(
                rec, label, result.controller, result.controller_order, controller
            )
        )
        self.entities.add(
            static.log_result(rec, label, result, extra={"interrupted": bool(interrupted)})
        )
        if config is not None and config != _scenario_config(self.scenario):
            self.entities.add(
                static.log_run_config(rec, config, path=f"{Entities.CONFIGS}/{label}")
            )

    def add(
        self,
        result: RunResult,
        *,
        name: str | None = None,
        config: SimConfig | None = None,
        controller: Any = None,
        model: Any = None,
        interrupted: bool = False,
    ) -> str:
        """Log one run: time series, events, 3D poses, properties. Flushed to disk at once.

        Parameters
        ----------
        result : RunResult
            The run (or the partial result of an interrupted one).
        name : str, optional
            Its name in legends and labels (default: the controller's name); for a sweep, e.g.
            ``"paper_dpp4 push.0.force_n=20"``.
        config : SimConfig, optional
            Its configuration (default: the scenario's first); gives push and wind heights and
            payloads when the events do not.
        controller : control.StateSpace or ControllerSpec, optional
            The controller it ran (default: the controller file of ``result.controller``).
        model : mujoco.MjModel, optional
            The model its bicycle is drawn from: the one it was simulated with (default: the
            writer's ``model``).
        interrupted : bool
            The run was stopped by the user; its log says so. A partial result from
            ``SimulationInterrupted`` is recognised by itself (its outcome event says so).

        Returns
        -------
        str
            The run's label in the entity paths.
        """
        if self._closed:
            raise RuntimeError("the recording is closed")
        interrupted = interrupted or _was_interrupted(result)
        index = len(self.labels)
        display = name or result.controller
        label = make_labels([display], taken=self.labels)[0]
        self.labels.append(label)
        color = color_of(index)
        config = config if config is not None else _scenario_config(self.scenario)
        geometry = self._geometry(result.body_names, self.model if model is None else model)
        self._place(result, geometry[0])

        display = display if label == safe_part(display) else label
        self.entities.update(log_series(self.rec, result, label, color, display_name=display))
        self.entities.update(log_ride(self.rec, result, label, color, display))
        log_events(self.rec, result, label, interrupted=interrupted)
        self.entities.add(Entities.events(label))
        if len(result.time_s) and self._layout is not None:
            self._log_bicycle(result, index, label, display, color, geometry, config)
        self._log_properties(result, label, controller, interrupted, config)
        self.rec.flush(timeout_sec=0.0)  # start writing this run out now, without waiting for it
        return label

    # -- closing ----------------------------------------------------------------------------

    def close(self) -> Path:
        """Flush, finish the file (footer) and move it onto :attr:`path`. Idempotent."""
        if self._closed:
            return self.path
        try:
            if self._world_shapes:
                self.entities.update(
                    log_world_geometry(
                        self.rec, Entities.GROUND, self._world_shapes, cover=np.array(self._offsets)
                    )
                )
            if not self._blueprint_sent:
                self.rec.send_blueprint(default_blueprint(self._layout, self.expected_runs or 1))
                self._blueprint_sent = True
            try:
                # with spawn, a viewer that died would make an unbounded flush wait forever
                if self.spawn:
                    self.rec.flush(timeout_sec=SPAWN_FLUSH_TIMEOUT_S)
                else:
                    self.rec.flush()
            except RuntimeError as exc:  # with spawn, the viewer's connection can fail
                if not self.spawn:
                    raise
                warnings.warn(
                    f"the Rerun viewer could not be reached ({exc}); the recording is still "
                    f"written to {self.path}",
                    RuntimeWarning,
                    stacklevel=2,
                )
        finally:
            self.rec.disconnect()
            self._closed = True
            commit(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Stop writing and delete the temporary file (the target is left untouched)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.rec.disconnect()
        finally:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None or _interruption(exc):
            self.close()
        else:
            self.abort()


def write_recording(
    path: str | Path,
    scenario: Any,
    runs: Sequence[RunResult],
    *,
    spawn: bool = False,
    model: Any = None,
    models: Sequence[Any] | None = None,
    names: Sequence[str | None] | None = None,
    configs: Sequence[SimConfig | None] | None = None,
    controllers: Sequence[Any] | None = None,
    interrupted: bool = False,
) -> Path:
    """Write a scenario's runs into one ``.rrd`` recording.

    Parameters
    ----------
    path : str or Path
        The file (``*.rrd``).
    scenario : object
        The scenario (``name``, ``path``, ``text``, ``configs``; see :class:`RecordingWriter`).
    runs : sequence of RunResult
        The runs, one bicycle and one colour each, in order.
    spawn : bool
        Also show them in a spawned Rerun viewer.
    model : mujoco.MjModel, optional
        The model of the 3D scene (default: the project's).
    models : sequence of mujoco.MjModel, optional
        Each run's own model of the 3D scene (the one it was simulated with; default:
        ``model``).
    names : sequence of str, optional
        Each run's name in legends and entity paths (default: its controller's name; repeated
        names get ``_2``, ``_3``, ...).
    configs : sequence of SimConfig, optional
        Each run's configuration (default: the scenario's ``config``).
    controllers : sequence, optional
        Each run's controller (``control.StateSpace`` or ``ControllerSpec``) for the properties.
    interrupted : bool
        The last run is the partial result of an interrupted simulation.

    Returns
    -------
    Path
        ``path``.
    """
    with RecordingWriter(
        path, scenario, spawn=spawn, model=model, expected_runs=len(runs)
    ) as writer:
        for i, result in enumerate(runs):
            writer.add(
                result,
                name=names[i] if names is not None else None,
                config=configs[i] if configs is not None else None,
                controller=controllers[i] if controllers is not None else None,
                model=models[i] if models is not None else None,
                interrupted=interrupted and i == len(runs) - 1,
            )
    return Path(path)
