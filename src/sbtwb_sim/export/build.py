"""Compile an exported controller with the system C compiler and drive it through ctypes.

:class:`CompiledController` builds ``IDENT.c`` (with ``IDENT.h`` beside it) and a small glue file
into a shared library in a temporary folder, loads it, and exposes ``IDENT_reset``,
``IDENT_step`` and ``IDENT_step_bounded``. The glue reads the header's macros and the layout of
``IDENT_state`` at compile time, so the Python side needs nothing but the two files.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["CFLAGS", "CompiledController", "compile_shared", "compiler"]

CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-pedantic")

_GLUE = """\
#include <stddef.h>
#include "{ident}.h"
const int sbtwb_glue_n_inputs = {ident}_N_INPUTS;
const int sbtwb_glue_n_states = {ident}_N_STATES;
const int sbtwb_glue_real_size = (int) sizeof({ident}_step(({ident}_state *) 0, 0));
const int sbtwb_glue_state_size = (int) sizeof({ident}_state);
const int sbtwb_glue_command_offset = (int) offsetof({ident}_state, command);
const double sbtwb_glue_rate_hz = {ident}_RATE_HZ;
const double sbtwb_glue_supply_v = {ident}_SUPPLY_V;
const char *const sbtwb_glue_inputs = {ident}_INPUTS;
const char *const sbtwb_glue_discretization = {ident}_DISCRETIZATION;
const char *const sbtwb_glue_anti_windup = {ident}_ANTI_WINDUP;
#ifdef {ident}_REJECTS_NONFINITE
const int sbtwb_glue_rejected_offset = (int) offsetof({ident}_state, rejected);
#else
const int sbtwb_glue_rejected_offset = -1;
#endif
"""


def compiler() -> str | None:
    """Path of the system C compiler ``cc`` (None when there is none)."""
    return shutil.which("cc")


def _first_error(stderr: str) -> str:
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln:
            return ln
    return lines[0] if lines else "no message"


def compile_shared(
    sources: Sequence[Path],
    output: Path,
    *,
    flags: Sequence[str] = CFLAGS,
    include: Path | None = None,
    key: str | None = None,
) -> Path:
    """Compile C files into a shared library with ``cc``.

    Raises
    ------
    InputError
        No compiler, or the sources do not compile (the compiler's first error, one line).
    """
    cc = compiler()
    if cc is None:
        raise InputError("no C compiler (cc) on this machine", key=key, value=str(sources[0]))
    cmd = [cc, *flags, "-shared", "-o", str(output), *map(str, sources), "-lm"]
    if include is not None:
        cmd.insert(1, f"-I{include}")
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise InputError(
            f"does not compile with cc: {_first_error(proc.stderr)}",
            file=str(sources[0]),
            key=key,
        )
    return output


def _function(lib: ctypes.CDLL, name: str, c_path: Path) -> Any:
    """The C function ``name`` of the loaded library.

    Raises
    ------
    InputError
        The file does not define it (it is not one ``sbtwb export`` wrote), naming the file.
    """
    try:
        return getattr(lib, name)
    except AttributeError:
        raise InputError(
            f"does not define {name}() (not a file 'sbtwb export' wrote?)", file=str(c_path)
        ) from None


class CompiledController:
    """An exported controller, compiled and loaded; the loop's controller implementation.

    It has the protocol of the loop's implementation seam (``inputs``, ``order``, ``reset()``,
    ``step(y, lo, hi) -> (u, u_a)``), so ``simulate(..., implementation=CompiledController(p))``
    closes the MuJoCo loop through the C code.

    Parameters
    ----------
    c_path : path
        ``DIR/IDENT.c``; ``DIR/IDENT.h`` must be beside it.
    flags : sequence of str
        Compiler flags (default :data:`CFLAGS`; add ``"-Werror"`` to insist on clean code).
    key : str, optional
        The option the path came from, for error messages.

    Attributes
    ----------
    ident : str
        The C prefix.
    n_inputs, order : int
        The number of measurements and of state words, from the header.
    inputs : tuple of str
        The measured signals, in order (``IDENT_INPUTS``).
    rate_hz, supply_v : float
        From the header.
    discretization, anti_windup : str
        How it was discretised and its anti-windup scheme (the loop's names), from the header.
    precision : str
        ``"float32"`` or ``"float64"`` (the size of the return type of ``IDENT_step``).
    """

    def __init__(
        self, c_path: str | Path, *, flags: Sequence[str] = CFLAGS, key: str | None = None
    ) -> None:
        c_path = Path(c_path)
        if c_path.suffix != ".c" or not c_path.is_file():
            raise InputError("must be an existing IDENT.c file", key=key, value=str(c_path))
        ident = c_path.stem
        header = c_path.with_suffix(".h")
        if not header.is_file():
            raise InputError(f"needs its header {header.name} beside it", file=str(c_path))
        self.ident = ident
        self.path = c_path
        with tempfile.TemporaryDirectory(prefix="sbtwb_cc_") as tmp:
            glue = Path(tmp) / "sbtwb_glue.c"
            glue.write_text(_GLUE.format(ident=ident), encoding="utf-8")
            lib = compile_shared(
                [c_path, glue],
                Path(tmp) / f"lib{ident}.so",
                flags=flags,
                include=c_path.parent,
                key=key,
            )
            try:
                self._lib = ctypes.CDLL(str(lib))  # the mapping outlives the deleted file
            except OSError as exc:  # e.g. an undefined symbol the file refers to
                raise InputError(
                    f"does not load: {str(exc).rsplit(': ', 1)[-1]}", file=str(c_path)
                ) from None
        lib = self._lib

        def const(name: str, ctype: type) -> float:
            return ctype.in_dll(lib, f"sbtwb_glue_{name}").value  # type: ignore[attr-defined]

        self.n_inputs = int(const("n_inputs", ctypes.c_int))
        self.order = int(const("n_states", ctypes.c_int))

        def text(name: str) -> str:
            value = ctypes.c_char_p.in_dll(lib, f"sbtwb_glue_{name}").value or b""
            return value.decode()

        self.inputs = tuple(x.strip() for x in text("inputs").split(",") if x.strip())
        self.discretization = text("discretization")
        self.anti_windup = text("anti_windup")
        if len(self.inputs) != self.n_inputs:
            raise InputError(
                f"{ident}_INPUTS names {len(self.inputs)} signal(s), {ident}_N_INPUTS is "
                f"{self.n_inputs}",
                file=str(header),
            )
        size = int(const("real_size", ctypes.c_int))
        if size not in (4, 8):
            raise InputError(
                f"{ident}_step must return float or double (size {size})", file=str(c_path)
            )
        self.precision = "float32" if size == 4 else "float64"
        self._real = ctypes.c_float if size == 4 else ctypes.c_double
        self._dtype = np.float32 if size == 4 else np.float64
        self.rate_hz = float(const("rate_hz", ctypes.c_double))
        self.supply_v = float(const("supply_v", ctypes.c_double))
        self._state = ctypes.create_string_buffer(int(const("state_size", ctypes.c_int)))
        self._command = self._real.from_buffer(
            self._state, int(const("command_offset", ctypes.c_int))
        )
        offset = int(const("rejected_offset", ctypes.c_int))
        self._rejected = ctypes.c_uint.from_buffer(self._state, offset) if offset >= 0 else None
        self._meas = (self._real * max(self.n_inputs, 1))()
        real_p = ctypes.POINTER(self._real)
        self._reset = _function(lib, f"{ident}_reset", c_path)
        self._reset.argtypes = [ctypes.c_void_p]
        self._reset.restype = None
        self._step = _function(lib, f"{ident}_step", c_path)
        self._step.argtypes = [ctypes.c_void_p, real_p]
        self._step.restype = self._real
        self._bounded = _function(lib, f"{ident}_step_bounded", c_path)
        self._bounded.argtypes = [ctypes.c_void_p, real_p, self._real, self._real]
        self._bounded.restype = self._real
        self.reset()

    @property
    def n_state_bytes(self) -> int:
        """``sizeof(IDENT_state)``."""
        return len(self._state)

    @property
    def command(self) -> float:
        """The last command before the clamp [V] (``s->command``)."""
        return float(self._command.value)

    @property
    def rejected(self) -> int:
        """``s->rejected``: samples refused for a non-finite measurement since the last reset
        (0 for code exported before the field existed)."""
        return 0 if self._rejected is None else int(self._rejected.value)

    def reset(self) -> None:
        """``IDENT_reset``: the controller at rest."""
        self._reset(self._state)

    def _load(self, measurements: float | Sequence[float]) -> None:
        values = np.atleast_1d(np.asarray(measurements, dtype=float))
        if values.size != self.n_inputs:
            raise InputError(
                f"needs {self.n_inputs} measurement(s)", key="measurements", value=values.size
            )
        for i, v in enumerate(values.tolist()):
            self._meas[i] = v

    def step_supply(self, measurements: float | Sequence[float]) -> float:
        """``IDENT_step``: one sample at +-supply; returns the applied voltage [V]."""
        self._load(measurements)
        return float(self._step(self._state, self._meas))

    def step(self, y: float | Sequence[float], lo: float, hi: float) -> tuple[float, float]:
        """``IDENT_step_bounded``: one sample with the bounds [lo, hi] [V], held inside the
        code's own clamp ``+-IDENT_SUPPLY_V``.

        The loop's implementation protocol (:mod:`sbtwb_sim.discrete`): returns the command
        before the clamp and the applied voltage [V], and advances the C state. The bounds are
        first moved into ``[-supply_v, supply_v]`` (``lo <= hi`` stays true), so the applied
        voltage never exceeds what ``IDENT_step`` on the microcontroller would return. A sample
        the code refuses (a non-finite measurement: it holds its output) returns the command
        NaN, so the loop ends the run as it ends one of the library's controller.
        """
        v = self.supply_v
        lo, hi = min(max(lo, -v), v), max(min(hi, v), -v)
        meas = self._meas
        if len(y) != self.n_inputs:  # type: ignore[arg-type]
            self._load(y)
        else:
            for i, v in enumerate(y):  # type: ignore[arg-type]
                meas[i] = v
        count = self._rejected
        before = count.value if count is not None else 0
        ua = self._bounded(self._state, meas, lo, hi)
        if count is not None and count.value != before:  # a non-finite measurement, refused
            return math.nan, ua  # the loop stops the run as it does the library's controller
        return self._command.value, ua

    def run(
        self, signal: np.ndarray, u_min: float = -math.inf, u_max: float = math.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Reset, then step through ``signal`` (shape (N,) or (N, n_inputs)).

        Returns
        -------
        applied, command : ndarray
            The returned (clamped) voltage and the command before the clamp, per sample [V].
        """
        sig = np.asarray(signal, dtype=float).reshape(len(signal), -1)
        self.reset()
        applied = np.empty(len(sig))
        command = np.empty(len(sig))
        bounded, state, meas, cmd = self._bounded, self._state, self._meas, self._command
        for k, row in enumerate(sig.tolist()):
            for i, v in enumerate(row):
                meas[i] = v
            applied[k] = bounded(state, meas, u_min, u_max)
            command[k] = cmd.value
        return applied, command
