"""Rendering of ``sbtwb/Balance-v0``: an RGB frame through ``mujoco.Renderer``, or a Rerun file.

``rgb_array``: the frame of the current state, drawn from a copy of the state (the simulation's
own data is not touched). It needs an OpenGL backend (``MUJOCO_GL=egl`` or ``osmesa`` on a
machine without a display); without one, the first ``render()`` raises InputError.

``rerun``: every finished episode is added to one ``.rrd`` recording (the project's layout,
:mod:`sbtwb_sim.recording`) as a run named ``episode_N``; ``close()`` finishes the file.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from ..errors import InputError
from ..loop.kernel import stepper_results
from .options import BalanceOptions

if TYPE_CHECKING:
    from .core import BalanceCore

__all__ = ["Renderer"]

_WIDTH, _HEIGHT = 480, 360


class Renderer:
    """What ``render_mode`` asks of one environment (module docstring)."""

    def __init__(self, mode: str | None, rrd_path: str | None, options: BalanceOptions) -> None:
        self.mode = mode
        self._gl: mujoco.Renderer | None = None
        self._model: Any = None
        self._data: Any = None
        self._writer: Any = None
        self._episodes = 0
        self._pending = False
        self.rrd_path: str | None = None
        if mode == "rerun":
            from ..recording import RecordingWriter

            if not rrd_path:  # a new name in the temporary folder (the writer writes it atomically)
                rrd_path = os.path.join(
                    tempfile.gettempdir(), f"sbtwb_balance_{uuid.uuid4().hex}.rrd"
                )
            self.rrd_path = str(rrd_path)

            scenario = SimpleNamespace(name="Balance-v0", path=None, text="", config=options.base)
            self._writer = RecordingWriter(rrd_path, scenario)

    @property
    def records(self) -> bool:
        """The episodes must be recorded (with the body poses)."""
        return self.mode == "rerun"

    def episode(self, core: BalanceCore) -> None:
        """A new episode began (the loop was built again)."""
        self._pending = self.mode == "rerun"

    def sample(self, core: BalanceCore) -> None:
        """One step was taken (nothing to do: the loop records)."""

    def finish(self, core: BalanceCore) -> None:
        """The episode so far goes into the recording (before a reset or at close)."""
        if not self._pending or core.stepper is None or core.stepper.recorded == 0:
            return
        self._pending = False
        self._episodes += 1
        result = stepper_results(core.stepper, f"episode_{self._episodes}")[0]
        self._writer.add(result, config=core.configs[0], model=core.stepper.physics.model)

    def frame(self, core: BalanceCore) -> np.ndarray | None:
        """The current RGB frame (``rgb_array``), else None."""
        if self.mode != "rgb_array" or core.stepper is None:
            return None
        model = core.stepper.physics.model
        if self._gl is None or self._model is not model:
            self.close_gl()
            try:
                self._gl = mujoco.Renderer(model, _HEIGHT, _WIDTH)
            except Exception as exc:  # no OpenGL context: MuJoCo's own error
                raise InputError(
                    f"no OpenGL backend for mujoco.Renderer ({exc}); set MUJOCO_GL=egl or osmesa",
                    key="render_mode",
                    value="rgb_array",
                ) from None
            self._model, self._data = model, mujoco.MjData(model)
        source = core.stepper.physics.data
        self._data.qpos[:] = source.qpos
        self._data.qvel[:] = source.qvel
        mujoco.mj_forward(self._model, self._data)
        self._gl.update_scene(self._data)
        return self._gl.render()

    def close_gl(self) -> None:
        """Free the OpenGL renderer."""
        if self._gl is not None:
            self._gl.close()
            self._gl = None

    def close(self, core: BalanceCore | None = None) -> None:
        """Finish the recording (with the episode in progress) and free the renderer."""
        if self._writer is not None:
            if core is not None:
                self.finish(core)
            self._writer.close()
            self._writer = None
        self.close_gl()
