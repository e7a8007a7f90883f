"""A controller described for people: poles, zeros, gain and transfer-function coefficients.

The coefficients are for *display* (reports, ``sbtwb reduce``), built from the computed roots
(``np.poly`` of the eigenvalues and of the invariant zeros), never used in a computation.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

__all__ = ["SystemDescription", "describe", "describe_controller"]


@dataclass
class SystemDescription:
    """A SISO system's poles, zeros, gain and monic-denominator transfer function.

    Attributes
    ----------
    order : int
        Number of states.
    poles, zeros : ndarray of complex
        Eigenvalues of A and invariant zeros (SLICOT AB08ND via python-control) [1/s].
    gain : float
        The zpk gain: ``D`` if ``D != 0``, else the first non-zero Markov parameter
        ``C A^(k-1) B``, so that ``G(s) = gain * prod(s - z) / prod(s - p)``.
    num, den : ndarray
        Transfer-function coefficients, descending powers, ``den`` monic.
    D : float
        The feed-through (high-frequency gain) [V/rad for a controller].
    """

    order: int
    poles: np.ndarray
    zeros: np.ndarray
    gain: float
    num: np.ndarray
    den: np.ndarray
    D: float

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly dict."""
        return {
            "order": self.order,
            "poles": _sorted(self.poles),
            "zeros": _sorted(self.zeros),
            "gain": self.gain,
            "num": self.num.tolist(),
            "den": self.den.tolist(),
            "D": self.D,
        }


def _sorted(values: np.ndarray) -> list[complex]:
    arr = np.asarray(values, dtype=complex)
    return [complex(z) for z in arr[np.lexsort((arr.imag, arr.real))]]


def describe(sys: control.StateSpace) -> SystemDescription:
    """Poles, zeros, gain and transfer-function coefficients of a SISO state-space system."""
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float)
    C = np.asarray(sys.C, dtype=float)
    d = float(np.asarray(sys.D, dtype=float)[0, 0])
    n = A.shape[0]
    poles = np.linalg.eigvals(A) if n else np.array([], dtype=complex)
    zeros = np.asarray(sys.zeros(), dtype=complex) if n else np.array([], dtype=complex)
    zeros = zeros[np.isfinite(zeros)]
    k = n - zeros.size
    if k <= 0 or d != 0.0:
        gain = d
    else:
        markov = C @ np.linalg.matrix_power(A, k - 1) @ B
        gain = float(markov[0, 0])
    den = np.real(np.poly(poles)) if n else np.array([1.0])
    num_core = np.real(np.poly(zeros)) * gain if zeros.size else np.array([gain])
    num = (
        np.concatenate([np.zeros(n + 1 - num_core.size), num_core])
        if n + 1 > num_core.size
        else num_core
    )
    # strip the leading zeros that are only padding
    num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
    return SystemDescription(order=n, poles=poles, zeros=zeros, gain=gain, num=num, den=den, D=d)


def describe_controller(sys: control.StateSpace) -> dict[str, object]:
    """A controller described as a JSON-friendly dict, whatever its number of inputs.

    One input: :func:`describe`'s dict. Several (a multi-measurement controller): ``order``,
    ``inputs`` (the input labels), ``poles`` (eigenvalues of A [1/s]), ``D`` (the feed-through
    row, one entry per input) and ``channels``: :func:`describe` of each input's column, keyed
    by the input's label.
    """
    if sys.ninputs == 1:
        return describe(sys).to_dict()
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    labels = [str(s) for s in sys.input_labels]
    poles = np.linalg.eigvals(A) if A.shape[0] else np.array([], dtype=complex)
    channels = {
        label: describe(control.ss(A, B[:, i : i + 1], C, D[:, i : i + 1])).to_dict()
        for i, label in enumerate(labels)
    }
    return {
        "order": int(A.shape[0]),
        "inputs": labels,
        "poles": _sorted(poles),
        "D": D[0].tolist(),
        "channels": channels,
    }
