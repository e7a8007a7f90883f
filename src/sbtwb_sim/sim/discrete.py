"""Controllers discretised at the loop rate and run the way a microcontroller would.

A continuous controller ``R(s)`` (a ``control.StateSpace``, e.g. the cascade realisation of
:func:`sbtwb_sim.controllers.load` or the output of ``reduce``) is discretised on its state-space
matrices with :func:`scipy.signal.cont2discrete` (Tustin, i.e. the bilinear transform, or
zero-order hold). No transfer-function polynomial is ever formed: the discrete state matrix of a
block-triangular cascade stays block triangular, and its eigenvalues are the mapped poles
``(1 + p T/2) / (1 - p T/2)`` (Tustin) or ``exp(p T)`` (ZOH). The 15th-order controller therefore
runs as fifteen coupled first-order updates, never as a 15th-order difference equation.

Each sample costs one small matrix-vector product: the update ``x+ = Ad x + Bd e``,
``u = Cd x + Dd e`` is fused into ``[x+; u] = M [x; e]`` with ``M = [[Ad, Bd], [Cd, Dd]]``.
"""

from __future__ import annotations

from typing import Literal

import control
import numpy as np
import scipy.signal

from ..errors import InputError

__all__ = ["METHODS", "DiscreteController", "discretize"]

METHODS = ("tustin", "zoh")
_SCIPY_METHOD = {"tustin": "bilinear", "zoh": "zoh"}


class DiscreteController:
    """A discrete-time SISO controller ``x[k+1] = A x[k] + B e[k]``, ``u[k] = C x[k] + D e[k]``.

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete matrices, shapes (n, n), (n, 1), (1, n), (1, 1). Input e [rad], output u [V].
    dt : float
        Sample period [s].
    method : str
        How it was obtained (``"tustin"``, ``"zoh"``), for the record.

    Notes
    -----
    :meth:`step` allocates nothing: it multiplies into one of two preallocated buffers and swaps
    them, so the state ``x`` lives in the first ``n`` entries of the current buffer.
    """

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        C: np.ndarray,
        D: np.ndarray,
        dt: float,
        method: str = "tustin",
    ) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        n = self.A.shape[0] if self.A.size else 0
        self.A = self.A.reshape(n, n)
        self.B = np.asarray(B, dtype=float).reshape(n, 1)
        self.C = np.asarray(C, dtype=float).reshape(1, n)
        self.D = np.asarray(D, dtype=float).reshape(1, 1)
        self.dt = float(dt)
        self.method = method
        self.M = np.block([[self.A, self.B], [self.C, self.D]])
        self._buf = np.zeros(n + 1)
        self._next = np.zeros(n + 1)

    @property
    def order(self) -> int:
        """Number of controller states."""
        return self.A.shape[0]

    @property
    def state(self) -> np.ndarray:
        """A copy of the current state x[k]."""
        return self._buf[: self.order].copy()

    def reset(self) -> None:
        """Put the controller at rest (x = 0)."""
        self._buf[:] = 0.0
        self._next[:] = 0.0

    def step(self, e: float) -> float:
        """One sample: return ``u[k] = C x[k] + D e[k]`` and advance the state to x[k+1].

        Parameters
        ----------
        e : float
            The error ``w - theta_measured`` [rad].

        Returns
        -------
        float
            The controller output [V] (before any supply limit).
        """
        buf = self._buf
        buf[-1] = e
        nxt = self._next
        np.dot(self.M, buf, out=nxt)
        self._buf, self._next = nxt, buf
        return float(nxt[-1])

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (discrete poles, z-plane)."""
        return np.linalg.eigvals(self.A) if self.order else np.array([], dtype=complex)

    def to_statespace(self) -> control.StateSpace:
        """The discrete system as a ``control.StateSpace`` with ``dt`` set."""
        return control.ss(self.A, self.B, self.C, self.D, self.dt)


def discretize(
    controller: control.StateSpace,
    rate_hz: float,
    method: Literal["tustin", "zoh"] = "tustin",
) -> DiscreteController:
    """Discretise a continuous SISO controller at the loop rate.

    Parameters
    ----------
    controller : control.StateSpace
        Continuous time, input e [rad], output U [V]. Its own state coordinates are kept (pass a
        numerically sound realisation: the cascades of :mod:`sbtwb_sim.realization` are).
    rate_hz : float
        Loop rate [Hz]; the sample period is ``1 / rate_hz``.
    method : {"tustin", "zoh"}
        Bilinear transform (no prewarping) or zero-order hold.

    Returns
    -------
    DiscreteController
    """
    if method not in METHODS:
        raise InputError(
            f"unknown discretisation (known: {', '.join(METHODS)})",
            key="discretization",
            value=method,
        )
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise InputError("must be finite and positive", key="loop_rate_hz", value=rate_hz)
    ss = control.ss(controller)
    if ss.ninputs != 1 or ss.noutputs != 1:
        raise InputError(
            "the controller must be SISO", key="controller", value=f"{ss.noutputs}x{ss.ninputs}"
        )
    if not ss.isctime():
        raise InputError("the controller must be continuous time", key="controller", value=ss.dt)
    dt = 1.0 / float(rate_hz)
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (ss.A, ss.B, ss.C, ss.D))
    n = ss.nstates
    if n == 0:
        return DiscreteController(
            np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), D, dt, method
        )
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method=_SCIPY_METHOD[method])
    return DiscreteController(Ad, Bd, Cd, Dd, dt, method)
