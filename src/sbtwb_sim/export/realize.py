"""The discrete controller laid out for C: fused state-space matrices or a biquad cascade.

Both layouts start from the loop's own discretisation (:func:`sbtwb_sim.discrete.discretize`),
so the exported code runs the very system the simulation runs:

- ``"ss"``: the loop's discrete matrices in the loop's state coordinates (the cascade realisation
  of :mod:`sbtwb_sim.realization`, block lower triangular and diagonally balanced by SLICOT
  TB01ID), unchanged. Float64 C code then differs from the Python controller only by the order of
  the additions.
- ``"sos"``: second-order sections of the discrete transfer function, built from the discrete
  poles (eigenvalues of the block-triangular ``Ad``) and transmission zeros (SLICOT AB08ND through
  ``control.StateSpace.zeros``), never from polynomial coefficients. The gain is ``Dd`` for a
  biproper system, else matched at one point of the unit circle. Rows are CMSIS-DSP's
  ``arm_biquad_cascade_df2T_f32`` order: ``b0, b1, b2, -a1, -a2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.signal

from ..discrete import DiscreteController, anti_windup_gain, discretize
from ..errors import InputError
from ..settings import DEFAULT_ANTI_WINDUP, check_loop_rate

__all__ = ["FORMS", "Realization", "cmsis_coefficients", "discrete_sos", "realize"]

FORMS = ("sos", "ss")


@dataclass(frozen=True)
class Realization:
    """What the C code holds.

    Attributes
    ----------
    form : str
        ``"ss"`` or ``"sos"``.
    discrete : DiscreteController
        The loop's discretised controller (the reference the C code must reproduce).
    n_inputs : int
        Number of measurements (the length of ``measurements`` in ``IDENT_step``).
    rate_hz : float
        The loop rate [Hz] it was discretised at.
    anti_windup : str
        The anti-windup scheme the code implements (the loop's names).
    gain : ndarray or None
        For ``"ss"``: the loop's anti-windup gain L of ``x+ = A x + B y + L (u_a - u)``
        (:func:`sbtwb_sim.discrete.anti_windup_gain`), shape (n,); None for no correction.
    sos : ndarray or None
        For ``"sos"``: the sections in scipy's layout, shape (n_sections, 6), rows
        ``b0, b1, b2, 1, a1, a2`` (the gain is in the first section).
    """

    form: str
    discrete: DiscreteController
    n_inputs: int
    rate_hz: float
    anti_windup: str
    gain: np.ndarray | None = None
    sos: np.ndarray | None = None

    @property
    def inputs(self) -> tuple[str, ...]:
        """The measured signal of each input, in order (the controller's ``input_labels``)."""
        return tuple(self.discrete.inputs)

    @property
    def order(self) -> int:
        """Number of states of the discrete controller."""
        return self.discrete.order


def _gain(dc: DiscreteController, zeros: np.ndarray, poles: np.ndarray) -> float:
    """The zpk gain k with H(z) = k prod(z - z_i) / prod(z - p_i)."""
    if zeros.size == poles.size and dc.D[0, 0] != 0.0:
        return float(dc.D[0, 0])
    # Match H at a point of the unit circle away from every pole and zero.
    best = None
    for angle in np.linspace(0.3, 2.8, 11):
        z0 = np.exp(1j * angle)
        dist = np.min(np.abs(np.concatenate([zeros, poles]) - z0)) if poles.size else 1.0
        if best is None or dist > best[0]:
            best = (dist, z0)
    assert best is not None
    z0 = best[1]
    n = dc.order
    h = complex(
        (dc.C @ np.linalg.solve(z0 * np.eye(n) - dc.A, dc.B) + dc.D)[0, 0] if n else dc.D[0, 0]
    )
    ratio = np.prod(z0 - zeros) / np.prod(z0 - poles)
    return float((h / ratio).real)


def discrete_sos(dc: DiscreteController) -> np.ndarray:
    """Second-order sections of a discrete SISO controller, from its poles and zeros.

    Parameters
    ----------
    dc : DiscreteController
        The discretised controller (input e [rad], output u [V]).

    Returns
    -------
    ndarray, shape (n_sections, 6)
        scipy's ``sos`` layout; ``scipy.signal.sosfilt`` runs it in direct form II transposed.
    """
    n = dc.order
    if n == 0:
        return np.array([[float(dc.D[0, 0]), 0.0, 0.0, 1.0, 0.0, 0.0]])
    ss = control.ss(dc.A, dc.B, dc.C, dc.D, dc.dt)
    poles = np.linalg.eigvals(dc.A)
    zeros = np.asarray(ss.zeros(), dtype=complex)
    zeros = zeros[np.isfinite(zeros)]
    k = _gain(dc, zeros, poles)
    # Real poles and zeros come out of LAPACK real; conjugate pairs must be exact conjugates.
    poles = _pair(poles)
    zeros = _pair(zeros)
    # zpk2sos pads missing zeros at z = 0, i.e. multiplies by z^d (an advance of d samples);
    # the system has them at infinity: take one factor z back out of d sections' numerators.
    delay = poles.size - zeros.size
    sos = scipy.signal.zpk2sos(zeros, poles, k, pairing="nearest")
    for row in sos:
        while delay > 0 and row[2] == 0.0 and np.any(row[:2] != 0.0):
            row[1:3] = row[0:2].copy()
            row[0] = 0.0
            delay -= 1
    if delay:
        raise InputError(
            "cannot lay out this controller's delay as sections", key="form", value="sos"
        )
    return sos


SOS_REAL_TOL = 1e-12
"""A discrete root with ``|Im z| <= SOS_REAL_TOL * max(1, |z|)`` is laid out as real.

Tighter than the reduction's ``REAL_TOL`` on purpose: the printed controllers' near-origin pair
maps to a pair of discrete poles within ``REAL_TOL`` of the real axis at ``z = 1``, which must
stay a conjugate pair (one biquad section) rather than become two real roots."""


def _pair(roots: np.ndarray) -> np.ndarray:
    """Make complex roots exact conjugate pairs and real roots exactly real."""
    tol = SOS_REAL_TOL
    real = roots[np.abs(roots.imag) <= tol * np.maximum(1.0, np.abs(roots))].real
    upper = roots[roots.imag > tol * np.maximum(1.0, np.abs(roots))]
    return np.concatenate([real.astype(complex), upper, upper.conj()])


def cmsis_coefficients(sos: np.ndarray) -> np.ndarray:
    """Rows ``b0, b1, b2, -a1, -a2`` per stage (CMSIS-DSP ``arm_biquad_cascade_df2T_f32``)."""
    sos = np.asarray(sos, dtype=float)
    a0 = sos[:, 3:4]
    b = sos[:, 0:3] / a0
    a = sos[:, 4:6] / a0
    return np.hstack([b, -a])


def realize(
    controller: control.StateSpace,
    rate_hz: float,
    form: str = "ss",
    method: str = "tustin",
    anti_windup: str = DEFAULT_ANTI_WINDUP,
) -> Realization:
    """Discretise a controller the loop's way and lay it out for C.

    Parameters
    ----------
    controller : control.StateSpace
        Continuous time; inputs the measurements, one output, the voltage [V].
    rate_hz : float
        Loop rate [Hz].
    form : {"ss", "sos"}
        State space (any number of inputs) or biquad cascade (one input).
    method : {"tustin", "zoh"}
        The discretisation (as the loop's ``discretization`` key).
    anti_windup : str
        The loop's anti-windup scheme (``[simulation] anti_windup``).

    Raises
    ------
    InputError
        An unknown form, a rate outside the loop's range, or ``"sos"`` for a multi-input controller.
    """
    if form not in FORMS:
        raise InputError(f"unknown form (known: {', '.join(FORMS)})", key="form", value=form)
    rate_hz = check_loop_rate(rate_hz, "rate_hz")  # the loop's range
    dc = discretize(controller, rate_hz, method)  # type: ignore[arg-type]
    n_inputs = dc.ninputs
    try:
        gain, used = anti_windup_gain(dc, anti_windup)
    except InputError as exc:
        raise InputError(exc.message, key="anti_windup", value=anti_windup) from None
    if form == "ss":
        return Realization("ss", dc, n_inputs, float(rate_hz), used, gain)
    if n_inputs != 1:
        raise InputError(
            f"a biquad cascade serves one input; this controller has {n_inputs} (use form ss)",
            key="form",
            value=form,
        )
    if used not in ("none", "conditioning"):
        raise InputError(
            "a biquad cascade implements anti-windup none or conditioning (use form ss)",
            key="anti_windup",
            value=anti_windup,
        )
    return Realization("sos", dc, n_inputs, float(rate_hz), used, None, discrete_sos(dc))
