"""Controllers as data: read and write the files of ``controllers/``.

The file format is documented in ``controllers/README.md``. :func:`load` returns a
``control.StateSpace`` realised through the printed roots (see :mod:`sbtwb_sim.realization`);
:func:`load_spec` also returns what the file says about itself and the printed coefficients.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np
import tomli_w

from .errors import InputError
from .fileio import read_toml, write_atomic
from .paths import controllers_dir, resolve_named_file
from .realization import polynomial_roots, realize_tf, realize_zpk
from .schema import check_keys, is_number
from .testpoints import reached

__all__ = ["DEFAULT_INPUTS", "SIGNALS", "ControllerSpec", "available", "load", "load_spec", "save"]

SIGNALS: tuple[str, ...] = ("tilt_error", "tilt", "tilt_rate", "wheel_speed")
"""The measured signals a controller may take (its ``inputs``): ``tilt_error`` = w -
theta_measured with w = 0 [rad], ``tilt`` = theta_measured [rad], ``tilt_rate`` = the gyro's
theta_dot [rad/s], ``wheel_speed`` = the encoder's online estimate of phi_dot, the flywheel's
speed relative to the frame [rad/s]. What each is under each sensor model: ``scenarios/README.md``.
"""

DEFAULT_INPUTS: tuple[str, ...] = ("tilt_error",)
"""The inputs of a file that declares none (every file written before ``inputs`` existed)."""

OUTPUT = "voltage"
"""The output label of every controller: the motor voltage command U [V]."""

_FORMATS = ("transfer_function", "zpk", "state_space")
_TOP_KEYS = {"name", "description", "source", "inputs", *_FORMATS}
_FORMAT_KEYS = {
    "transfer_function": {"num", "den"},
    "zpk": {"zeros", "poles", "gain"},
    "state_space": {"A", "B", "C", "D"},
}


@dataclass
class ControllerSpec:
    """A controller file, parsed.

    Attributes
    ----------
    name : str
        The controller's name (the file's ``name`` key, else its stem).
    path : Path
        The file it was read from.
    description, source : str
        Free text from the file.
    form : str
        ``"transfer_function"``, ``"zpk"`` or ``"state_space"``.
    data : dict
        The format table as printed (numbers as floats).
    system : control.StateSpace
        The realisation (continuous time, inputs labelled by ``inputs``, output ``"voltage"``
        [V]).
    inputs : tuple of str
        The measured signals, in the order of the system's inputs (:data:`SIGNALS`).
    """

    name: str
    path: Path
    description: str
    source: str
    form: str
    data: dict[str, Any] = field(repr=False)
    system: control.StateSpace = field(repr=False)
    inputs: tuple[str, ...] = DEFAULT_INPUTS

    @property
    def order(self) -> int:
        """Number of states of the realisation."""
        return self.system.nstates

    def printed_poles(self) -> np.ndarray:
        """The poles as the file prints them: roots of ``den``, the ``poles`` list, or eig(A)."""
        if self.form == "transfer_function":
            return polynomial_roots(self.data["den"])
        if self.form == "zpk":
            return _expand_roots(self.data["poles"], self.path, "zpk.poles")
        return np.linalg.eigvals(np.asarray(self.data["A"], dtype=float))

    def printed_zeros(self) -> np.ndarray:
        """The zeros as the file prints them (roots of ``num`` or the ``zeros`` list)."""
        if self.form == "transfer_function":
            num = np.trim_zeros(np.asarray(self.data["num"], dtype=float), "f")
            return polynomial_roots(num) if num.size else np.array([], dtype=complex)
        if self.form == "zpk":
            return _expand_roots(self.data["zeros"], self.path, "zpk.zeros")
        return control.ss(*[np.asarray(self.data[k], dtype=float) for k in "ABCD"]).zeros()


def available() -> list[str]:
    """Names of the controller files shipped in ``controllers/``."""
    return sorted(p.stem for p in controllers_dir().glob("*.toml"))


def _resolve(name_or_path: str | Path) -> Path:
    return resolve_named_file(name_or_path, controllers_dir(), "controller")


def _numbers(value: Any, file: str, key: str, ndim: int) -> np.ndarray:
    """A finite float array of the given rank, or an InputError naming file and key."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError("must be numbers", file=file, key=key, value=value) from None
    if arr.ndim != ndim:
        shape = "a list of numbers" if ndim == 1 else "a list of rows (a matrix)"
        raise InputError(f"must be {shape}", file=file, key=key, value=value)
    if not np.all(np.isfinite(arr)):
        raise InputError("must be finite", file=file, key=key, value=value)
    return arr


def _expand_roots(items: Any, file: Path | str, key: str) -> np.ndarray:
    """Roots written as reals or ``[re, im]``; each complex one gains its conjugate."""
    if not isinstance(items, list):
        raise InputError("must be a list", file=str(file), key=key, value=items)
    out: list[complex] = []
    written: list[complex] = []  # as the file gives them, before conjugates are added
    for item in items:
        if isinstance(item, int | float) and not isinstance(item, bool):
            z = complex(float(item), 0.0)
        elif (
            isinstance(item, list)
            and len(item) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in item)
        ):
            z = complex(float(item[0]), float(item[1]))
        else:
            raise InputError(
                "each root must be a number or [re, im]", file=str(file), key=key, value=item
            )
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            raise InputError("must be finite", file=str(file), key=key, value=item)
        if z.imag != 0.0 and z.conjugate() in written:
            raise InputError(
                "give each complex root once (its conjugate is added); this one's conjugate is "
                "already listed",
                file=str(file),
                key=key,
                value=item,
            )
        written.append(z)
        out.append(z)
        if z.imag != 0.0:
            out.append(z.conjugate())
    return np.array(out, dtype=complex)


def _parse(path: Path) -> ControllerSpec:
    file = str(path)
    _, doc = read_toml(path, "a controller file")
    form = _form(doc, file)
    table = doc[form]
    inputs = _inputs(doc.get("inputs", list(DEFAULT_INPUTS)), file)
    if form != "state_space" and len(inputs) != 1:
        raise InputError(
            f"a [{form}] controller has one input; several need [state_space]",
            file=file,
            key="inputs",
            value=doc["inputs"],
        )
    if form == "transfer_function":
        data, system = _transfer_function(table, file)
    elif form == "zpk":
        data, system = _zpk(table, file)
    else:
        data, system = _state_space(table, file, len(inputs))
    name = doc.get("name", path.stem)
    system = control.ss(
        system.A, system.B, system.C, system.D, inputs=list(inputs), outputs=[OUTPUT], name=name
    )
    return ControllerSpec(
        name=name,
        path=path,
        description=doc.get("description", ""),
        source=doc.get("source", ""),
        form=form,
        data=data,
        system=system,
        inputs=inputs,
    )


def _form(doc: dict[str, Any], file: str) -> str:
    """The document's one format table, after its keys and the text keys are checked."""
    check_keys(doc, _TOP_KEYS, file, "", f"unknown key (known: {', '.join(sorted(_TOP_KEYS))})")
    forms = [f for f in _FORMATS if f in doc]
    if len(forms) != 1:
        raise InputError(
            f"needs exactly one of the tables {', '.join(_FORMATS)}; found {len(forms)}",
            file=file,
            key="/".join(forms) if forms else None,
        )
    form = forms[0]
    known = _FORMAT_KEYS[form]
    check_keys(doc[form], known, file, form, f"unknown key (known: {', '.join(sorted(known))})")
    for key in known:
        if key not in doc[form]:
            raise InputError("missing", file=file, key=f"{form}.{key}")
    for key in ("name", "description", "source"):
        if key in doc and not isinstance(doc[key], str):
            raise InputError("must be a string", file=file, key=key, value=doc[key])
    return form


def _transfer_function(table: dict[str, Any], file: str) -> tuple[dict[str, Any], Any]:
    """``[transfer_function]``: the printed coefficients and their realisation."""
    num = _numbers(table["num"], file, "transfer_function.num", 1)
    den = _numbers(table["den"], file, "transfer_function.den", 1)
    num_t, den_t = np.trim_zeros(num, "f"), np.trim_zeros(den, "f")
    if den_t.size == 0:
        raise InputError(
            "the denominator is zero", file=file, key="transfer_function.den", value=table["den"]
        )
    if num_t.size > den_t.size:
        raise InputError(
            f"improper: numerator degree {num_t.size - 1} > denominator degree {den_t.size - 1}",
            file=file,
            key="transfer_function.num",
            value=table["num"],
        )
    return {"num": num.tolist(), "den": den.tolist()}, realize_tf(num, den)


def _zpk(table: dict[str, Any], file: str) -> tuple[dict[str, Any], Any]:
    """``[zpk]``: the printed roots and gain, and their realisation."""
    zeros = _expand_roots(table["zeros"], file, "zpk.zeros")
    poles = _expand_roots(table["poles"], file, "zpk.poles")
    gain = table["gain"]
    if not is_number(gain) or not math.isfinite(gain):
        raise InputError("must be a finite number", file=file, key="zpk.gain", value=gain)
    if zeros.size > poles.size:
        raise InputError(
            f"improper: {zeros.size} zeros > {poles.size} poles",
            file=file,
            key="zpk.zeros",
            value=table["zeros"],
        )
    data = {"zeros": table["zeros"], "poles": table["poles"], "gain": float(gain)}
    return data, realize_zpk(zeros, poles, float(gain))


def _state_space(table: dict[str, Any], file: str, m: int) -> tuple[dict[str, Any], Any]:
    """``[state_space]`` with ``m`` inputs: the matrices (shapes checked) and the system."""
    if all(table[k] == [] for k in "ABC"):  # a static gain: no states, only D (save writes it)
        mats = {
            "A": np.zeros((0, 0)),
            "B": np.zeros((0, m)),
            "C": np.zeros((1, 0)),
            "D": _numbers(table["D"], file, "state_space.D", 2),
        }
    else:
        mats = {k: _numbers(table[k], file, f"state_space.{k}", 2) for k in "ABCD"}
    n = mats["A"].shape[0]
    expected = {"A": (n, n), "B": (n, m), "C": (1, n), "D": (1, m)}
    for k, shape in expected.items():
        if mats[k].shape != shape:
            raise InputError(
                f"must have shape {shape[0]}x{shape[1]} (n = {n}, {m} input(s)), has "
                f"{mats[k].shape[0]}x{mats[k].shape[1]}",
                file=file,
                key=f"state_space.{k}",
                value=table[k],
            )
    data = {k: v.tolist() for k, v in mats.items()}
    if n == 0:
        return data, control.ss([], [], [], mats["D"])
    return data, control.ss(mats["A"], mats["B"], mats["C"], mats["D"])


def _inputs(value: Any, file: str) -> tuple[str, ...]:
    """The ``inputs`` key: a non-empty list of distinct names from :data:`SIGNALS`."""
    ok = isinstance(value, list) and value and all(isinstance(v, str) for v in value)
    if not ok or any(v not in SIGNALS for v in value) or len(set(value)) != len(value):
        raise InputError(
            f"must be a non-empty list of distinct names from {', '.join(SIGNALS)}",
            file=file,
            key="inputs",
            value=value,
        )
    return tuple(value)


def load_spec(name_or_path: str | Path) -> ControllerSpec:
    """Read a controller file by name (``controllers/NAME.toml``) or by path.

    Raises
    ------
    InputError
        Unknown name, missing file, malformed content (one line naming file, key and value).
    """
    spec = _parse(_resolve(name_or_path))
    reached("midway")
    return spec


def load(name_or_path: str | Path) -> control.StateSpace:
    """The controller ``R(s)`` of a file, as a numerically sound ``control.StateSpace``.

    Parameters
    ----------
    name_or_path : str or Path
        A name from ``controllers/`` (e.g. ``"paper_r15"``) or a path to a ``.toml`` file.

    Returns
    -------
    control.StateSpace
        Continuous time; ``input_labels`` are the file's ``inputs`` (default ``["tilt_error"]``,
        e = w - theta [rad]), ``output_labels`` ``["voltage"]`` (U [V]). Realised from the
        printed roots, so its poles agree with the roots of the printed denominator.
    """
    return load_spec(name_or_path).system


def save(
    system: control.StateSpace | control.TransferFunction,
    path: str | Path,
    *,
    name: str | None = None,
    description: str = "",
    source: str = "",
    inputs: list[str] | tuple[str, ...] | None = None,
) -> Path:
    """Write a continuous-time controller as a ``[state_space]`` controller file.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        One output (the voltage [V]), one input per measured signal.
    path : str or Path
        The file to write.
    name, description, source : str, optional
        The file's top-level keys.
    inputs : sequence of str, optional
        The measured signals (:data:`SIGNALS`); default: the system's ``input_labels`` when they
        are signal names, else ``["tilt_error"]`` for a single input. Written as ``inputs``
        unless they are the default.

    Written by :func:`sbtwb_sim.fileio.write_atomic`: a failure leaves no half-written file and no
    temporary file.
    """
    ss = control.ss(system)
    if ss.noutputs != 1:
        raise InputError(
            "controller files hold one-output systems (the voltage)",
            key="system",
            value=f"{ss.noutputs}x{ss.ninputs}",
        )
    if inputs is None:
        labels = list(ss.input_labels)
        if all(x in SIGNALS for x in labels):
            inputs = labels
        elif ss.ninputs == 1:
            inputs = list(DEFAULT_INPUTS)
        else:
            raise InputError(
                "name the measured signal of each input (inputs=[...])",
                key="inputs",
                value=labels,
            )
    inputs = list(_inputs(list(inputs), str(path)))
    if len(inputs) != ss.ninputs:
        raise InputError(
            f"the system has {ss.ninputs} input(s)", file=str(path), key="inputs", value=inputs
        )
    if not ss.isctime():
        raise InputError("controller files hold continuous-time systems", key="dt", value=ss.dt)
    path = Path(path)
    doc: dict[str, Any] = {"name": name or path.stem}
    if description:
        doc["description"] = description
    if source:
        doc["source"] = source
    if tuple(inputs) != DEFAULT_INPUTS:
        doc["inputs"] = inputs
    doc["state_space"] = {k: np.atleast_2d(getattr(ss, k)).tolist() for k in "ABCD"}
    if ss.nstates == 0:
        doc["state_space"].update(A=[], B=[], C=[])
    return write_atomic(path, tomli_w.dumps(doc))
