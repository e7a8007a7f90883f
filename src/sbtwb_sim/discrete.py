"""Controllers discretised at the loop rate and run the way a microcontroller would.

A continuous controller ``R(s)`` (a ``control.StateSpace``, e.g. the cascade realisation of
:func:`sbtwb_sim.controllers.load` or the output of ``reduce``) is discretised on its state-space
matrices with :func:`scipy.signal.cont2discrete` (Tustin, i.e. the bilinear transform, or
zero-order hold). No transfer-function polynomial is ever formed: the discrete state matrix of a
block-triangular cascade stays block triangular, and its eigenvalues are the mapped poles
``(1 + p T/2) / (1 - p T/2)`` (Tustin) or ``exp(p T)`` (ZOH). The 15th-order controller therefore
runs as fifteen coupled first-order updates, never as a 15th-order difference equation.

A controller has one output (the voltage command u [V]) and m >= 1 inputs, the measured signals
named by its ``input_labels`` (:data:`sbtwb_sim.controllers.SIGNALS`; ``["tilt_error"]`` for the
paper's controllers).
Each sample costs one small matrix-vector product: the update ``x+ = Ad x + Bd y``,
``u = Cd x + Dd y`` is fused into ``[x+; u] = M [x; y]`` with ``M = [[Ad, Bd], [Cd, Dd]]``.

Anti-windup (``[simulation] anti_windup``)
-----------------------------------------
The loop applies ``u_a = clip(u, lo, hi)``: the supply, intersected with the driver's current
window (:class:`sbtwb_sim.physics.drive.Drive`). Every scheme corrects the state update by the
difference between the applied voltage and the command::

    x+ = Ad x + Bd y + L (u_a - u)

so nothing changes while the command is not limited (``u_a == u`` exactly: the correction is not
even evaluated), and the schemes differ only in the gain L (n x 1):

``"none"``
    L = 0: the state is updated as if the command had been applied.
``"conditioning"``
    The controller's state follows the measurement that would have produced the applied voltage
    (Hanus' conditioning). For a SISO controller with ``Dd != 0``, ``e_eff = (u_a - Cd x) / Dd``
    and ``x+ = Ad x + Bd e_eff``, i.e. ``L = Bd / Dd``; while saturated the state then obeys
    ``x+ = (Ad - Bd Dd^-1 Cd) x + Bd Dd^-1 u_a`` (its poles are the controller's zeros). With m > 1
    inputs the measurement vector is changed by the smallest (2-norm) correction that yields
    ``u_a``: ``y_eff = y + Dd^+ (u_a - u)``, ``L = Bd Dd^+`` (``Dd^+ = Dd^T / (Dd Dd^T)``, the
    Moore-Penrose pseudo-inverse of the 1 x m row; it depends on the units of the inputs). When
    ``Dd = 0`` (``|Dd| <= 1e-12 max|M|``: a ZOH-discretised strictly proper controller, or a
    Tustin one without feed-through) no measurement produces ``u_a``, and conditioning falls
    back to the back-calculation gain below (the result's ``anti_windup_gain`` says which).
``"back_calculation"``
    The observer form of anti-windup (Astrom and Rundqwist, 1989): the controller is treated as
    an observer of its own output, ``L = Ad P Cd^T / (Cd P Cd^T + 1)`` with P the stabilising
    solution of the discrete Riccati equation ``P = Ad P Ad^T - Ad P Cd^T (Cd P Cd^T + 1)^-1
    Cd P Ad^T + I`` (scipy.linalg.solve_discrete_are), so ``Ad - L Cd`` is Schur stable whenever
    ``(Ad, Cd)`` is detectable (a minimal realisation is). The unit weights refer to the
    realisation's own state coordinates.

Estimator-based controllers (state feedback on an observer) are, as files, state-space
controllers like any other: the loop feeds their estimator the applied voltage through this same
correction (conditioning: the estimator's input is the measurement that would have produced it).

With ``delay_samples = 1`` the command computed at sample k is applied at k+1. The controller
conditions its state at sample k on its command clipped to the bounds of sample k (the voltage it
will apply, as far as it can know); the loop then applies that command clipped to the bounds of
sample k+1. Without a current limit the bounds are the constant supply, and the two are the same.

The implementation seam
-----------------------
The loop advances the controller through one object with this protocol
(:class:`ControllerImplementation`; :class:`LoopController` is the library's own)::

    inputs: tuple[str, ...]      the measured signals it takes, in this order (SIGNALS)
    order: int                   its number of states (for the record)
    reset() -> None              put it at rest (x = 0), before a run
    step(y, lo, hi) -> (u, u_a)  one sample: y the measurements (floats, in ``inputs`` order),
                                 [lo, hi] the voltage bounds of this sample [V] (lo <= hi; +-inf
                                 when unlimited); returns the command u [V] and the voltage it
                                 assumes applied, u_a = clip(u, lo, hi), and advances its state
                                 with its anti-windup inside.

``simulate(..., implementation=obj)`` substitutes any object with this protocol (e.g. a controller
compiled to C and loaded with ctypes). A non-finite u stops the run (``diverged``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, Protocol, runtime_checkable

import control
import numpy as np
import scipy.linalg
import scipy.signal

from .controllers import DEFAULT_INPUTS, SIGNALS
from .errors import InputError
from .settings import ANTI_WINDUP, DEFAULT_ANTI_WINDUP

__all__ = [
    "METHODS",
    "SIGNALS",
    "BatchController",
    "ControllerImplementation",
    "DiscreteController",
    "LoopController",
    "SingleAdapter",
    "anti_windup_gain",
    "controller_inputs",
    "discretize",
]

_D_ZERO = 1e-12

METHODS = ("tustin", "zoh")
_SCIPY_METHOD = {"tustin": "bilinear", "zoh": "zoh"}


class DiscreteController:
    """A discrete-time controller ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``.

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete matrices, shapes (n, n), (n, m), (1, n), (1, m). Inputs y (the measured signals
        of ``inputs``, SI units), output u [V].
    dt : float
        Sample period [s].
    method : str
        How it was obtained (``"tustin"``, ``"zoh"``), for the record.
    inputs : sequence of str, optional
        The signal of each input (:data:`SIGNALS`); default ``("tilt_error",)`` for m = 1.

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
        inputs: Sequence[str] | None = None,
    ) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        n = self.A.shape[0] if self.A.size else 0
        self.A = self.A.reshape(n, n)
        self.D = np.atleast_2d(np.asarray(D, dtype=float))
        m = self.D.size
        self.D = self.D.reshape(1, m)
        self.B = np.asarray(B, dtype=float).reshape(n, m)
        self.C = np.asarray(C, dtype=float).reshape(1, n)
        self.dt = float(dt)
        self.method = method
        self.inputs = tuple(inputs) if inputs is not None else DEFAULT_INPUTS * m
        if len(self.inputs) != m:
            raise InputError(
                f"{m} input(s) but {len(self.inputs)} signal name(s)",
                key="inputs",
                value=list(self.inputs),
            )
        self.M = np.block([[self.A, self.B], [self.C, self.D]])
        self._buf = np.zeros(n + m)
        self._next = np.zeros(n + 1)

    @property
    def order(self) -> int:
        """Number of controller states."""
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of measured inputs m."""
        return self.D.shape[1]

    @property
    def state(self) -> np.ndarray:
        """A copy of the current state x[k]."""
        return self._buf[: self.order].copy()

    def reset(self) -> None:
        """Put the controller at rest (x = 0)."""
        self._buf[:] = 0.0
        self._next[:] = 0.0

    def step(self, e: float | Sequence[float]) -> float:
        """One sample: return ``u[k] = C x[k] + D y[k]`` and advance the state to x[k+1].

        Parameters
        ----------
        e : float or sequence of float
            The measurements y[k] (a float for a single input, e.g. the error
            ``w - theta_measured`` [rad]).

        Returns
        -------
        float
            The controller output [V] (before any limit; no anti-windup here: see
            :class:`LoopController`).
        """
        n = self.order
        self._buf[n:] = e
        np.dot(self.M, self._buf, out=self._next)
        self._buf[:n] = self._next[:n]
        return float(self._next[n])

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (discrete poles, z-plane)."""
        return np.linalg.eigvals(self.A) if self.order else np.array([], dtype=complex)

    def to_statespace(self) -> control.StateSpace:
        """The discrete system as a ``control.StateSpace`` with ``dt`` set."""
        return control.ss(
            self.A, self.B, self.C, self.D, self.dt, inputs=list(self.inputs), outputs=["voltage"]
        )


def _back_calculation_gain(dc: DiscreteController) -> np.ndarray:
    """``L = A P C^T / (C P C^T + 1)``, P from the DARE with unit weights (module docstring)."""
    n = dc.order
    try:
        P = scipy.linalg.solve_discrete_are(dc.A.T, dc.C.T, np.eye(n), np.eye(1))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InputError(
            f"no back-calculation gain for this controller ({exc}): (A, C) must be detectable",
            key="anti_windup",
            value="back_calculation",
        ) from None
    return (dc.A @ P @ dc.C.T / (dc.C @ P @ dc.C.T + 1.0)[0, 0]).ravel()


def anti_windup_gain(dc: DiscreteController, scheme: str) -> tuple[np.ndarray | None, str]:
    """The gain L of ``x+ = A x + B y + L (u_a - u)`` for a scheme (module docstring).

    Parameters
    ----------
    dc : DiscreteController
        The discretised controller.
    scheme : {"none", "conditioning", "back_calculation"}
        The anti-windup scheme.

    Returns
    -------
    L : ndarray of shape (n,) or None
        None for ``"none"`` or a controller without states.
    used : str
        The scheme the gain implements (``"back_calculation"`` when conditioning falls back on
        ``D = 0``).
    """
    if scheme not in ANTI_WINDUP:
        raise InputError(
            f"must be one of {', '.join(ANTI_WINDUP)}", key="anti_windup", value=scheme
        )
    if scheme == "none" or dc.order == 0:
        return None, scheme
    if scheme == "conditioning":
        dd = float((dc.D @ dc.D.T)[0, 0])
        if math.sqrt(dd) > _D_ZERO * max(1.0, float(np.max(np.abs(dc.M)))):
            return (dc.B @ dc.D.T).ravel() / dd, "conditioning"
    return _back_calculation_gain(dc), "back_calculation"


@runtime_checkable
class ControllerImplementation(Protocol):
    """What the loop needs of a controller (the implementation seam; module docstring)."""

    inputs: tuple[str, ...]
    order: int

    def reset(self) -> None:
        """Put the controller at rest (x = 0)."""

    def step(self, y: Sequence[float], lo: float, hi: float) -> tuple[float, float]:
        """One sample: the command u [V] and the applied voltage clip(u, lo, hi) [V]."""
        ...


class LoopController:
    """The library's controller implementation: a :class:`DiscreteController` with anti-windup.

    One bicycle's face of :class:`BatchController` (the loop's own update, a batch of one), with
    the scalar protocol of :class:`ControllerImplementation`: what a substitute implementation
    (e.g. a C controller) is compared with.

    Parameters
    ----------
    dc : DiscreteController
        The discretised controller.
    anti_windup : {"none", "conditioning", "back_calculation"}
        The scheme (module docstring).

    Attributes
    ----------
    gain : ndarray or None
        The anti-windup gain L (n,), None without correction.
    scheme : str
        The scheme L implements (conditioning falls back to back-calculation when ``D = 0``).
    """

    def __init__(self, dc: DiscreteController, anti_windup: str = DEFAULT_ANTI_WINDUP) -> None:
        self.dc = dc
        self.inputs = dc.inputs
        self.order = dc.order
        self.gain, self.scheme = anti_windup_gain(dc, anti_windup)
        self._batch = BatchController(dc, [anti_windup])  # the one update, a batch of one
        self._lo = np.zeros(1)
        self._hi = np.zeros(1)
        self._y = np.zeros((1, dc.ninputs))

    def reset(self) -> None:
        """Put the controller at rest (x = 0)."""
        self._batch.reset()

    @property
    def state(self) -> np.ndarray:
        """A copy of the current state x[k]."""
        return self._batch.states[0]

    def step(self, y: Sequence[float], lo: float, hi: float) -> tuple[float, float]:
        """One sample (see :class:`ControllerImplementation`)."""
        self._y[0] = y
        self._lo[0] = lo
        self._hi[0] = hi
        u, ua = self._batch.step(self._y, self._lo, self._hi)
        return float(u[0]), float(ua[0])


def discretize(
    controller: control.StateSpace,
    rate_hz: float,
    method: Literal["tustin", "zoh"] = "tustin",
) -> DiscreteController:
    """Discretise a continuous SISO controller at the loop rate.

    Parameters
    ----------
    controller : control.StateSpace
        Continuous time, inputs the measured signals named by its ``input_labels`` (see
        :func:`controller_inputs`), output U [V]. Its own state coordinates are kept (pass a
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
    if ss.noutputs != 1 or ss.ninputs < 1:
        raise InputError(
            "the controller must have one output (the voltage) and at least one input",
            key="controller",
            value=f"{ss.noutputs}x{ss.ninputs}",
        )
    inputs = controller_inputs(ss)
    if not ss.isctime():
        raise InputError("the controller must be continuous time", key="controller", value=ss.dt)
    dt = 1.0 / float(rate_hz)
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (ss.A, ss.B, ss.C, ss.D))
    n = ss.nstates
    if n == 0:
        m = ss.ninputs
        return DiscreteController(
            np.zeros((0, 0)), np.zeros((0, m)), np.zeros((1, 0)), D, dt, method, inputs
        )
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method=_SCIPY_METHOD[method])
    return DiscreteController(Ad, Bd, Cd, Dd, dt, method, inputs)


def controller_inputs(system: control.StateSpace) -> tuple[str, ...]:
    """The measured signal of each input of a controller, from its ``input_labels``.

    A single input whose label is not a signal name (python-control's default ``u[0]``, or the
    ``e`` of older code) is the tilt error; with several inputs every label must be one of
    :data:`SIGNALS`, each at most once.
    """
    labels = list(system.input_labels)
    if len(labels) == 1 and labels[0] not in SIGNALS:
        return DEFAULT_INPUTS
    bad = [x for x in labels if x not in SIGNALS]
    if bad or len(set(labels)) != len(labels):
        raise InputError(
            f"controller inputs must be distinct names from {', '.join(SIGNALS)}",
            key="inputs",
            value=labels,
        )
    return tuple(labels)


class BatchController:
    """One controller for N bicycles, updated as one array operation per sample.

    Every bicycle runs the same discretised controller (the same ``M``) with its own state and
    its own anti-windup gain (a row of zeros for ``"none"``): with ``X`` the N x n states and
    ``Y`` the N x m measurements, ``[X+, u] = [X, Y] M^T`` and ``X+ += (u_a - u) L`` row by row.
    The product is ``numpy.einsum`` without BLAS: each row is summed in the same order whatever
    N is, so a bicycle's run is bit for bit the same in a batch of any size (a BLAS
    matrix-matrix product blocks rows differently for different N and rounds differently in the
    last bit, which a chaotic fall or a quantised sensor can grow; a campaign's table would then
    depend on its batch size). It differs from :class:`LoopController`'s matrix-vector product in
    the last bit only.

    Parameters
    ----------
    dc : DiscreteController
        The discretised controller.
    schemes : sequence of str
        The anti-windup scheme of each bicycle.
    """

    def __init__(self, dc: DiscreteController, schemes: Sequence[str]) -> None:
        self.dc = dc
        self.inputs = dc.inputs
        self.order = dc.order
        n, m, N = dc.order, dc.ninputs, len(schemes)
        self.size = N
        self._n = n
        gains = [anti_windup_gain(dc, s) for s in schemes]
        self.schemes = [used for _, used in gains]
        L = np.zeros((N, n))
        for i, (g, _) in enumerate(gains):
            if g is not None:
                L[i] = g
        self._L = L
        self._any_gain = bool(np.any(L != 0.0))
        self._buf = np.zeros((N, n + m))
        self._nxt = np.zeros((N, n + 1))
        self._swap = m == 1
        self._M = np.ascontiguousarray(dc.M)

    def reset(self) -> None:
        """Every bicycle's controller at rest (x = 0)."""
        self._buf[:] = 0.0
        self._nxt[:] = 0.0

    def reset_rows(self, rows: np.ndarray) -> None:
        """Put the controllers of some bicycles at rest (finished runs stop changing)."""
        self._buf[rows] = 0.0

    @property
    def states(self) -> np.ndarray:
        """A copy of the N x n states."""
        return self._buf[:, : self._n].copy()

    def step(self, Y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample for all: commands u (N,) and the voltages clip(u, lo, hi) (N,) [V]."""
        n = self._n
        buf, nxt = self._buf, self._nxt
        buf[:, n:] = Y
        np.einsum("nj,kj->nk", buf, self._M, out=nxt)
        u = nxt[:, n].copy()
        ua = np.maximum(u, lo)
        np.minimum(ua, hi, out=ua)
        if self._any_gain:
            d = ua - u
            dd = d.dot(d)
            if dd != 0.0:
                if not dd < math.inf:
                    d[~np.isfinite(d)] = 0.0
                nxt[:, :n] += self._L * d[:, None]
        if self._swap:  # one input: [x+, u] has the shape of [x, y]
            self._buf, self._nxt = nxt, buf
        else:
            buf[:, :n] = nxt[:, :n]
        return u, ua


class SingleAdapter:
    """A :class:`ControllerImplementation` (one bicycle) seen as a batch of one."""

    def __init__(self, impl: ControllerImplementation) -> None:
        self.impl = impl
        self.inputs = tuple(impl.inputs)
        self.order = int(impl.order)
        self.size = 1

    def reset(self) -> None:
        """Reset the implementation."""
        self.impl.reset()

    def reset_rows(self, rows: np.ndarray) -> None:
        """Nothing to do: the run of the only bicycle is over."""

    def step(self, Y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample through the implementation's own ``step``."""
        u, ua = self.impl.step(tuple(Y[0].tolist()), float(lo[0]), float(hi[0]))
        return np.array([u], dtype=float), np.array([ua], dtype=float)
