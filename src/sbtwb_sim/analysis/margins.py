"""Gain, phase and delay margins of the loop ``L = R P``, from a dense frequency grid.

The loop is cut at the plant input: ``L = R P`` for a tilt-error controller, ``L = -R M`` for a
multi-measurement one (``M`` the plant from its input to the measured signals, see
:func:`sbtwb_sim.analysis.feedback.loop_transfer`); every loop path passes that one cut, so
``L`` is SISO either way. For the paper's controllers ``L`` has unstable open-loop poles (the
plant's pendulum pole and the controller's pole near +10.3) and a near-origin integrator, so the
usual "one gain margin, one phase margin" reading does not apply. This module computes:

- the Nyquist count: the winding of ``1 + L(j w)`` around 0 on a dense, adaptively refined grid
  ``w in [w_min, w_max]`` (``w_min`` between the near-origin roots and the others, and not
  inside the simple axis band of :mod:`sbtwb_sim.poles` when there are near-origin roots: closer
  in, the response of a near-defective cluster is round-off; ``w_max = 1e4 * max |lambda|``),
  doubled for negative frequencies. With ``P`` the open-loop poles in the
  right half-plane and ``n0_ol``, ``n0_cl`` the open- and closed-loop roots in the near-origin
  cluster (the indentation), the number of unstable closed-loop poles is
  ``Z = P - W + (n0_ol - n0_cl) / 2``. It is compared with the eigenvalue count.
- the phase crossovers (``L(j w)`` on the negative real axis): each gives a gain factor
  ``k = 1 / |L|`` at which a closed-loop pole crosses the axis. The loop stays stable for
  ``k_lower < k < k_upper``, the nearest factors below and above 1: ``k_upper`` is the upper gain
  margin, ``k_lower`` the *lower* gain margin (reducing the gain that far destabilises, as it must
  with unstable open-loop poles). Both are checked on the closed-loop eigenvalues at
  ``k (1 -+ 0.02)``.
- the gain crossovers (``|L(j w)| = 1``): the phase margin at each is ``arg L + 180 deg``
  wrapped to (-180, 180]; the phase margin is the one of least magnitude (the smallest phase
  rotation, lag or lead, that destabilises). The delay margin is
  ``min_i (PM_i mod 360 deg) / w_i``: the smallest pure delay that puts ``L`` on -1.

The margins are defined only when the nominal loop is stable; otherwise the crossings are still
listed.

Round-off. Each value ``L(j w_i)`` comes with a round-off floor ``phi_i`` (from the scales of
:class:`~sbtwb_sim.analysis.frequency.FrequencyResponse`, ``_FLOOR * eps * (s_R |P| + |R| s_P)``,
plus ``_TINY`` ~ 1e-289 below which subnormal products have no relative precision). A sample
whose ``|Im L|`` (or ``| log|L| |`` times ``|L|``) is below its floor has no sign: a stretch of
such samples, where ``L(j w)`` is real (or of unit magnitude) to round-off, counts as one
crossing when the signs on either side differ and as none when they agree, so round-off cannot
start a root search per sample. The grid is not refined for the phase and magnitude of ``L``
where ``|L|`` is round-off. The number of root searches of each kind is capped at
``2 (n_R + n_P) + 2`` (more than ``Im L = 0`` or ``|L| = 1`` can have roots); a search is
bracketed (``brentq``, at most ``_MAXITER`` iterations). The grid's refinement stops at
``_MAX_POINTS`` samples (the worst intervals first; ``grid["budget_reached"]`` says so). So
``margins()`` costs a bounded number of frequency evaluations on any loop.
``grid["crossings_dropped"]`` counts brackets beyond the cap.

python-control's ``stability_margins`` reports one crossing of each kind and does not
know about the unstable open-loop poles; it agrees with this module on simple stable loops (a
test checks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.optimize

from ..poles import MARGINAL, UNSTABLE, AxisBand, axis_band, classify
from .feedback import check_loop, closed_loop, controller_inputs, measurement, open_loop_matrix
from .frequency import FrequencyResponse
from .verdict import BAND_REL, verdict

__all__ = ["Margins", "loop_response", "margins"]

_REFINE = 0.15  # max change of arg(1 + L), arg L [rad] and log|L| between neighbouring samples
_MAX_POINTS = 100_000  # the grid's budget: refinement stops there (grid["budget_reached"])
_CHECK = 0.02  # relative step either side of a gain bound for the eigenvalue check
_FLOOR = 1e3  # round-off floor of L, in units of eps times its scale
_MAXITER = 100  # brentq iterations per crossing
# below this |L| (~1e-289) products of subnormal numbers have lost their relative precision
_TINY = _FLOOR * np.finfo(float).tiny / np.finfo(float).eps


@dataclass
class Margins:
    """The margins of ``L`` at the plant input (see the module docstring for what each means).

    Attributes
    ----------
    defined : bool
        True when the nominal loop is stable (the margins below are then meaningful).
    gain_upper, gain_lower : float or None
        Gain factors ``k_upper > 1`` and ``k_lower < 1`` bounding the stable range of ``k R``;
        None where no crossing bounds it (or ``defined`` is False).
    gain_upper_db, gain_lower_db : float or None
        The same in dB (``gain_lower_db`` is negative).
    gain_interval_checked : bool or None
        Whether the closed-loop eigenvalues confirm stability just inside and instability just
        outside each finite bound.
    phase_margin_deg : float or None
        The signed phase margin of least magnitude [deg], at ``phase_margin_omega`` [rad/s].
    delay_margin_s : float or None
        The smallest destabilising pure delay [s], at ``delay_margin_omega`` [rad/s].
    gain_crossovers : list of dict
        ``{"omega": w, "phase_margin_deg": pm}`` at every ``|L(j w)| = 1``.
    phase_crossovers : list of dict
        ``{"omega": w, "gain_factor": k}`` at every crossing of the negative real axis.
    nyquist : dict
        The count: winding, open-loop RHP poles, origin clusters, predicted and eigenvalue
        counts of unstable closed-loop poles, ``consistent``.
    grid : dict
        ``omega_min``, ``omega_max``, ``points``, ``budget_reached`` (the refinement stopped at
        ``_MAX_POINTS`` samples), ``crossings_dropped`` (brackets beyond the cap on root
        searches; see the module docstring).
    """

    defined: bool
    gain_upper: float | None
    gain_lower: float | None
    gain_upper_db: float | None
    gain_lower_db: float | None
    gain_interval_checked: bool | None
    phase_margin_deg: float | None
    phase_margin_omega: float | None
    delay_margin_s: float | None
    delay_margin_omega: float | None
    gain_crossovers: list[dict[str, float]] = field(default_factory=list)
    phase_crossovers: list[dict[str, float]] = field(default_factory=list)
    nyquist: dict[str, object] = field(default_factory=dict)
    grid: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly dict."""
        return dict(self.__dict__)

    def headline(self) -> dict[str, float | None]:
        """The four figures of a table, None where undefined.

        Returns
        -------
        dict
            ``gain_upper_db``, ``gain_lower_db`` [dB], ``phase_margin_deg`` [deg],
            ``delay_margin_s`` [s].
        """
        return {
            "gain_upper_db": self.gain_upper_db,
            "gain_lower_db": self.gain_lower_db,
            "phase_margin_deg": self.phase_margin_deg,
            "delay_margin_s": self.delay_margin_s,
        }


def _db(k: float | None) -> float | None:
    return None if k is None else 20.0 * math.log10(k)


def _count_unstable(
    plant: control.StateSpace, controller: control.StateSpace, band_rel: float
) -> int:
    ev = np.linalg.eigvals(np.asarray(closed_loop(plant, controller).A, dtype=float))
    # every pole beyond the cluster band counts, simple or not (poles.classify would also count
    # a simple pole between the simple and the cluster band)
    return int(np.count_nonzero(ev.real > axis_band(ev, band_rel).cluster))


def _scaled(controller: control.StateSpace, k: float) -> control.StateSpace:
    return control.ss(
        controller.A,
        controller.B,
        k * controller.C,
        k * controller.D,
        inputs=list(controller_inputs(controller)),
    )


class _Loop:
    """``L(j w)`` with a round-off floor, each factor's form computed once.

    ``L = sum_i R_i (-M_i)`` over the controller's inputs ``i`` (``R_i`` its column, ``M_i`` the
    plant from its input to that measured signal): for a tilt-error controller ``R P``.
    """

    def __init__(self, plant: control.StateSpace, controller: control.StateSpace) -> None:
        Ap, Bp = (np.asarray(getattr(plant, k), dtype=float) for k in "AB")
        Ar, Br, Cr, Dr = (np.asarray(getattr(controller, k), dtype=float) for k in "ABCD")
        Cm, Dm, _ = measurement(plant, controller)
        self._pairs = [
            (
                FrequencyResponse(control.ss(Ap, Bp, -Cm[i : i + 1], -Dm[i : i + 1])),
                FrequencyResponse(control.ss(Ar, Br[:, i : i + 1], Cr, Dr[:, i : i + 1])),
            )
            for i in range(Cm.shape[0])
        ]
        self.order = plant.nstates + controller.nstates

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        return self.evaluate(omega)[0]

    def evaluate(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``L(j w)`` and its round-off floor ``phi`` (absolute)."""
        eps = np.finfo(float).eps
        total = floor = None
        for fp, fr in self._pairs:
            p, sp = fp.evaluate(omega)
            r, sr = fr.evaluate(omega)
            with np.errstate(invalid="ignore", over="ignore"):
                term = _FLOOR * eps * (sr * np.abs(p) + np.abs(r) * sp)
                total = r * p if total is None else total + r * p
                floor = term if floor is None else floor + term
        return total, floor + _TINY  # type: ignore[operator,return-value]

    def at(self, x: float) -> complex:
        return complex(self(np.array([x]))[0])


def loop_response(
    plant: control.StateSpace, controller: control.StateSpace, omega: np.ndarray
) -> np.ndarray:
    """``L(j w)`` at the plant input (``R(j w) P(j w)`` for a tilt-error controller).

    Each factor comes from its own realisation (``sum_i R_i(j w) (-M_i(j w))`` over the
    controller's inputs). Evaluating the product keeps the plant's zero at s = 0 and the
    controller's poles at s = 0 apart, which the cascade realisation would have to resolve at
    low frequency.
    """
    return _Loop(plant, controller)(omega)


def _grid(
    loop: _Loop,
    w_min: float,
    w_max: float,
    marks: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    base = np.geomspace(w_min, w_max, 6000)
    extra = []
    for m in marks:
        if w_min < m < w_max:
            extra.append(m * np.geomspace(0.9, 1.1, 41))
    w = np.unique(np.concatenate([base, *extra])) if extra else base
    g, phi = loop.evaluate(w)
    budget_reached = False
    for _ in range(40):
        one = 1.0 + g
        with np.errstate(all="ignore"):
            d1 = np.abs(np.angle(one[1:] / one[:-1]))
            d2 = np.abs(np.angle(g[1:] / g[:-1]))
            d3 = np.abs(np.diff(np.log(np.abs(g) + 1e-300)))
            # the phase and magnitude of L mean nothing where |L| is round-off
            real = np.abs(g) > phi
            both = real[1:] & real[:-1]
        bad = np.flatnonzero((d1 > _REFINE) | (both & ((d2 > _REFINE) | (d3 > _REFINE))))
        if bad.size == 0:
            break
        room = _MAX_POINTS - w.size
        if room < bad.size:  # refine the worst intervals first, up to the budget
            budget_reached = True
            worst = np.maximum(d1, np.where(both, np.maximum(d2, d3), 0.0))[bad]
            bad = np.sort(bad[np.argsort(-worst, kind="stable")[: max(room, 0)]])
            if bad.size == 0:
                break
        mids = np.sqrt(w[bad] * w[bad + 1])
        gm, phim = loop.evaluate(mids)
        w = np.concatenate([w, mids])
        g = np.concatenate([g, gm])
        phi = np.concatenate([phi, phim])
        order = np.argsort(w)
        w, g, phi = w[order], g[order], phi[order]
    return w, g, phi, budget_reached


def _brackets(f: np.ndarray, floor: np.ndarray, cap: int) -> tuple[list[tuple[int, int]], int]:
    """Index pairs ``(i, j)`` where ``f`` changes sign, round-off ignored; at most ``cap``.

    Samples with ``|f| <= floor`` have no sign. Between two consecutive signed samples of
    opposite sign there is one crossing, however many unsigned samples lie between them. When
    there are more than ``cap``, the ``cap`` brackets whose ends stand furthest above the floor
    (relative) are kept. Returns the brackets (in order) and the number dropped.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        signed = np.flatnonzero(np.abs(f) > floor)
    if signed.size < 2:
        return [], 0
    sg = np.sign(f[signed])
    k = np.flatnonzero(sg[1:] != sg[:-1])
    pairs = np.stack([signed[k], signed[k + 1]], axis=1)
    dropped = 0
    if len(pairs) > cap:
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.abs(f) / np.maximum(floor, np.finfo(float).tiny)
        strength = np.minimum(ratio[pairs[:, 0]], ratio[pairs[:, 1]])
        keep = np.sort(np.argsort(-strength, kind="stable")[:cap])
        dropped = len(pairs) - cap
        pairs = pairs[keep]
    return [(int(i), int(j)) for i, j in pairs], dropped


def _root(fun, lo: float, hi: float) -> float:
    """A bracketed root of ``fun`` in ``[lo, hi]``, at most ``_MAXITER`` iterations."""
    r, _info = scipy.optimize.brentq(
        fun, lo, hi, xtol=1e-14, rtol=1e-12, maxiter=_MAXITER, full_output=True, disp=False
    )
    return float(r)


def _frequency_range(
    ev_ol: np.ndarray, ev_cl: np.ndarray, band: AxisBand
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """``w_min``, ``w_max``, the marks to refine around, and the near-origin mask of the roots.

    ``w_min`` lies between the near-origin cluster (the roots within the band in magnitude) and
    the rest, at least 1e5 from each when possible, and, when there is a cluster, never inside
    the simple axis band of :mod:`sbtwb_sim.poles`: round-off moves the roots of a (near-)
    defective cluster by about that much, so closer to the origin the computed frequency
    response is round-off, whatever the computed roots say.
    """
    roots = np.concatenate([ev_ol, ev_cl])
    mags = np.abs(roots)
    origin = mags <= band.cluster
    outer = mags[~origin]
    a = float(np.max(mags[origin])) if np.any(origin) else 0.0
    b = float(np.min(outer)) if outer.size else 1.0
    w_min = math.sqrt(max(a, 1e-10 * b) * b)
    if np.any(origin):
        w_min = max(w_min, band.simple)
    w_max = 1e4 * max(1.0, float(np.max(mags)))
    marks = np.concatenate([np.abs(roots.imag), mags])
    return w_min, w_max, marks[marks > 0], origin


def _nyquist(
    ev_ol: np.ndarray, ev_cl: np.ndarray, origin: np.ndarray, g: np.ndarray, band_rel: float
) -> dict[str, object]:
    """The Nyquist count from ``g = L(j w)`` on the grid, against the eigenvalue count."""
    one = 1.0 + g
    phase = np.unwrap(np.angle(one))
    tail = -float(np.angle(one[-1]))  # from w_max to infinity, where 1 + L -> 1 + D_L
    delta_half = float(phase[-1] - phase[0]) + tail
    winding = delta_half / math.pi  # full line: twice the half line, over 2 pi
    origin_ol, origin_cl = origin[: ev_ol.size], origin[ev_ol.size :]
    labels_ol = classify(ev_ol, band_rel)[0]
    labels_cl = classify(ev_cl, band_rel)[0]
    off_axis_marginal = bool(
        np.any((labels_ol == MARGINAL) & ~origin_ol) or np.any((labels_cl == MARGINAL) & ~origin_cl)
    )
    n0_ol = int(np.count_nonzero(origin_ol))
    n0_cl = int(np.count_nonzero(origin_cl))
    p_rhp = int(np.count_nonzero((labels_ol == UNSTABLE) & ~origin_ol))
    predicted = p_rhp - winding + (n0_ol - n0_cl) / 2.0
    z_eig = int(np.count_nonzero((labels_cl == UNSTABLE) & ~origin_cl))
    consistent = (
        (not off_axis_marginal)
        and abs(predicted - round(predicted)) < 0.25
        and (round(predicted) == z_eig)
    )
    return {
        "winding_ccw": winding,
        "open_loop_rhp_poles": p_rhp,
        "open_loop_origin_roots": n0_ol,
        "closed_loop_origin_roots": n0_cl,
        "predicted_unstable": predicted,
        "eigenvalue_unstable": z_eig,
        "consistent": bool(consistent),
        "note": (
            "an open- or closed-loop root lies on the imaginary axis away from the origin; the "
            "count does not apply"
            if off_axis_marginal
            else "Z = P - W + (n0_ol - n0_cl)/2"
        ),
    }


def _phase_crossovers(
    loop: _Loop, w: np.ndarray, g: np.ndarray, phi: np.ndarray, cap: int
) -> tuple[list[dict[str, float]], int]:
    """Where ``Im L`` changes sign with ``Re L < 0``: ``omega`` and the gain factor ``1/|L|``."""
    at = loop.at
    crossings: list[dict[str, float]] = []
    pairs, dropped = _brackets(g.imag, phi, cap)
    for i, j in pairs:
        wc = _root(lambda x: at(x).imag, w[i], w[j])
        val = at(wc)
        if val.real < 0:
            crossings.append({"omega": wc, "gain_factor": float(1.0 / abs(val.real))})
    return crossings, dropped


def _gain_crossovers(
    loop: _Loop, w: np.ndarray, g: np.ndarray, phi: np.ndarray, cap: int
) -> tuple[list[dict[str, float]], int]:
    """Where ``|L| = 1`` (``log|L|`` known to within ``phi / |L|``): omega and phase margin."""
    at = loop.at
    crossings: list[dict[str, float]] = []
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.log(np.abs(g))
        lg_floor = phi / np.abs(g)
    pairs, dropped = _brackets(lg, lg_floor, cap)
    for i, j in pairs:
        wc = _root(lambda x: math.log(abs(at(x))), w[i], w[j])
        val = at(wc)
        pm = math.degrees(math.atan2(val.imag, val.real)) + 180.0
        pm = (pm + 180.0) % 360.0 - 180.0
        if pm == -180.0:
            pm = 180.0
        crossings.append({"omega": wc, "phase_margin_deg": float(pm)})
    return crossings, dropped


def _gain_interval(
    plant: control.StateSpace,
    controller: control.StateSpace,
    phase_cross: list[dict[str, float]],
    band_rel: float,
) -> tuple[float | None, float | None, bool | None]:
    """``k_upper``, ``k_lower`` and whether the eigenvalues confirm them (module docstring)."""
    ks = [c["gain_factor"] for c in phase_cross]
    above = [k for k in ks if k > 1.0]
    below = [k for k in ks if k < 1.0]
    k_up = min(above) if above else None
    k_low = max(below) if below else None
    checks = []
    for k in (k_up, k_low):
        if k is None:
            continue
        inside = k * (1 - _CHECK) if k > 1 else k * (1 + _CHECK)
        outside = k * (1 + _CHECK) if k > 1 else k * (1 - _CHECK)
        checks.append(
            _count_unstable(plant, _scaled(controller, inside), band_rel) == 0
            and _count_unstable(plant, _scaled(controller, outside), band_rel) > 0
        )
    return k_up, k_low, (all(checks) if checks else None)


def _least_phase_margin(
    gain_cross: list[dict[str, float]],
) -> tuple[float | None, float | None, float | None, float | None]:
    """The phase margin of least magnitude and its omega, the delay margin and its omega."""
    if not gain_cross:
        return None, None, None, None
    best = min(gain_cross, key=lambda c: abs(c["phase_margin_deg"]))
    delays = [
        (math.radians(c["phase_margin_deg"]) % (2 * math.pi) / c["omega"], c["omega"])
        for c in gain_cross
    ]
    dm, dm_w = min(delays)
    return best["phase_margin_deg"], best["omega"], dm, dm_w


def margins(
    plant: control.StateSpace,
    controller: control.StateSpace,
    *,
    band_rel: float = BAND_REL,
) -> Margins:
    """Gain, phase and delay margins and the Nyquist count of ``L``, cut at the plant input.

    Parameters
    ----------
    plant, controller : control.StateSpace
        Continuous time: the SISO plant and a controller of one output whose inputs are
        measured signals (:func:`sbtwb_sim.analysis.feedback.closed_loop`).
    band_rel : float
        The relative band of the imaginary axis (as in :func:`sbtwb_sim.analysis.verdict`);
        roots within it in magnitude form the near-origin cluster of the Nyquist indentation.

    Returns
    -------
    Margins
    """
    check_loop(plant, controller)
    ev_ol = np.linalg.eigvals(open_loop_matrix(plant, controller))
    ev_cl = np.linalg.eigvals(np.asarray(closed_loop(plant, controller).A, dtype=float))
    w_min, w_max, marks, origin = _frequency_range(ev_ol, ev_cl, axis_band(ev_cl, band_rel))
    loop = _Loop(plant, controller)
    w, g, phi, budget_reached = _grid(loop, w_min, w_max, marks)
    cap = 2 * loop.order + 2
    nyquist = _nyquist(ev_ol, ev_cl, origin, g, band_rel)
    phase_cross, dropped_p = _phase_crossovers(loop, w, g, phi, cap)
    gain_cross, dropped_g = _gain_crossovers(loop, w, g, phi, cap)

    defined = verdict(plant, controller, band_rel=band_rel).stable is True
    k_up = k_low = checked = pm_deg = pm_w = dm = dm_w = None
    if defined:
        k_up, k_low, checked = _gain_interval(plant, controller, phase_cross, band_rel)
        pm_deg, pm_w, dm, dm_w = _least_phase_margin(gain_cross)
    return Margins(
        defined=bool(defined),
        gain_upper=k_up,
        gain_lower=k_low,
        gain_upper_db=_db(k_up),
        gain_lower_db=_db(k_low),
        gain_interval_checked=checked,
        phase_margin_deg=pm_deg,
        phase_margin_omega=pm_w,
        delay_margin_s=dm,
        delay_margin_omega=dm_w,
        gain_crossovers=gain_cross,
        phase_crossovers=phase_cross,
        nyquist=nyquist,
        grid={
            "omega_min": w_min,
            "omega_max": w_max,
            "points": int(w.size),
            "budget_reached": budget_reached,
            "crossings_dropped": dropped_p + dropped_g,
        },
    )
