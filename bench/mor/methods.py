"""The reduction methods under test, run the same way: ``sbtwb_sim.reduction`` and pyMOR peers.

Every method returns an :class:`Outcome` holding the whole reduced system and, for the error
computation, the stable parts of the full and of the reduced system. The project's methods
(``reduce_detailed``) decompose the system themselves; the pyMOR peers reduce the stable part of
the same decomposition (``sbtwb_sim.reduction.decompose``) and add the unstable part back, exactly
as the project's methods do.

The project's methods run through one cached :class:`sbtwb_sim.reduction.Reductor` per model and
method (the decomposition, the Gramian factors and DPP's ordering are computed once; every order
is then a truncation). ``Outcome.seconds`` is what one reduction costs on its own: the reductor's
set-up plus this order's truncation; ``Outcome.setup_seconds`` is the set-up alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import numpy as np

from sbtwb_sim.errors import ReductionError

__all__ = [
    "PROJECT_METHODS",
    "Outcome",
    "available_methods",
    "clear_reductors",
    "pymor_available",
    "reductor",
    "run_method",
    "run_nearest",
    "stable_part",
]

#: The project's methods benchmarked, in report order.
PROJECT_METHODS = ("dpp", "dpp-real", "balanced", "spa", "schur", "hankel", "modal")
#: The external peers (pyMOR), when it imports.
PYMOR_METHODS = ("pymor-bt", "pymor-mt")
#: The index names of ``ReductionResult.index_name`` that are Hankel singular values.
_HSV_NAMES = ("hsv", "hankel", "hankel singular values", "hankel_singular_values")


@dataclass
class Outcome:
    """One reduction.

    Attributes
    ----------
    method : str
        Method name.
    order : int
        Order of the whole reduced system (unstable part included), as obtained.
    system : control.StateSpace
        The reduced system.
    full_stable, reduced_stable : control.StateSpace
        Stable parts of the full and of the reduced system, each with its feedthrough D (their
        difference is the error system: the unstable parts, kept exactly, cancel).
    n_unstable : int
        Number of poles of the full system kept exactly (unstable part).
    hsv : numpy.ndarray or None
        Hankel singular values of the full stable part, largest first (where the method has them).
    seconds : float
        Wall time of the reduction [s].
    """

    method: str
    order: int
    system: control.StateSpace
    full_stable: control.StateSpace
    reduced_stable: control.StateSpace
    n_unstable: int
    hsv: np.ndarray | None
    seconds: float
    setup_seconds: float = 0.0


#: (id(sys), method) -> (sys, reductor, set-up seconds); the system is held so its id stays unique
_REDUCTORS: dict[tuple[int, str], tuple[object, object, float]] = {}


def reductor(sys: control.StateSpace, method: str) -> tuple[object, float]:
    """The cached reductor of ``sys`` and ``method`` and the seconds its set-up took."""
    from sbtwb_sim.reduction import Reductor

    key = (id(sys), method)
    hit = _REDUCTORS.get(key)
    if hit is not None and hit[0] is sys:
        return hit[1], hit[2]
    start = time.perf_counter()
    red = Reductor(sys, method=method)
    red.indices  # noqa: B018 - the shared work: Gramian factors, DPP's ordering
    seconds = time.perf_counter() - start
    if len(_REDUCTORS) > 64:
        _REDUCTORS.clear()
    _REDUCTORS[key] = (sys, red, seconds)
    return red, seconds


def clear_reductors() -> None:
    """Forget the cached reductors (frees their memory)."""
    _REDUCTORS.clear()


def pymor_available() -> bool:
    """Whether pyMOR imports (the optional extra ``pymor``)."""
    try:
        import pymor.reductors.bt  # noqa: F401
    except Exception:
        return False
    return True


def available_methods(with_pymor: bool = True) -> tuple[str, ...]:
    """The project's methods that the reduction module offers, then the pyMOR peers if present."""
    from sbtwb_sim.reduction import METHODS

    methods = tuple(m for m in PROJECT_METHODS if m in METHODS)
    if with_pymor and pymor_available():
        methods += PYMOR_METHODS
    return methods


def _with_d(stable: control.StateSpace, d: np.ndarray) -> control.StateSpace:
    """The strictly proper stable part with the feedthrough ``d`` put in."""
    return control.ss(np.asarray(stable.A), np.asarray(stable.B), np.asarray(stable.C), d)


def stable_part(sys: control.StateSpace) -> tuple[control.StateSpace, int]:
    """``G_s + D``: the stable part of ``sys`` as ``decompose`` splits it, with the feedthrough.

    Also returns the number of unstable poles. ``decompose`` gives G = G_s + G_u + D with G_s and
    G_u strictly proper, so G - G_u = G_s + D.
    """
    from sbtwb_sim.reduction import decompose

    parts = decompose(sys)
    return _with_d(parts.stable, np.asarray(parts.D)), int(parts.unstable.nstates)


def run_method(sys: control.StateSpace, order: int, method: str) -> Outcome:
    """Reduce ``sys`` to ``order`` (whole system) with ``method``.

    Raises
    ------
    sbtwb_sim.errors.ReductionError
        When the order is not possible (for example it would split a complex pair).
    """
    if method in PYMOR_METHODS:
        return _run_pymor(sys, order, method)
    red, setup = reductor(sys, method)
    start = time.perf_counter()
    result = red.reduce_detailed(order)  # type: ignore[attr-defined]
    seconds = setup + time.perf_counter() - start
    reduced = result.system
    reduced_stable, n_u_reduced = stable_part(reduced)
    if n_u_reduced != result.n_unstable:
        raise ReductionError(
            f"{method}: the reduced system has {n_u_reduced} unstable poles, the full one "
            f"{result.n_unstable}; the stable-part error would be wrong"
        )
    name = str(getattr(result, "index_name", "")).lower()
    hsv = np.asarray(result.indices, dtype=float) if name in _HSV_NAMES else None
    return Outcome(
        method,
        int(reduced.nstates),
        reduced,
        _with_d(result.decomposition.stable, np.asarray(result.decomposition.D)),
        reduced_stable,
        int(result.n_unstable),
        hsv,
        seconds,
        setup,
    )


def run_nearest(sys: control.StateSpace, order: int, method: str) -> Outcome:
    """:func:`run_method` at ``order``, else at the nearest order that works (``order`` +- 1, ...).

    Orders that would split a complex pair raise ``ReductionError``; the nearest valid one is used
    instead (ties go to the larger order) and the outcome's ``order`` says which.
    """
    n = int(sys.nstates)
    first: ReductionError | None = None
    for delta in (0, 1, -1, 2, -2):
        r = order + delta
        if not 0 <= r <= n:
            continue
        try:
            return run_method(sys, r, method)
        except ReductionError as exc:
            first = first or exc
    assert first is not None
    raise first


def _to_state_space(rom: object) -> control.StateSpace:
    """A pyMOR LTIModel as a python-control StateSpace (a descriptor E is inverted)."""
    a, b, c, d, e = rom.to_matrices()  # type: ignore[attr-defined]
    a, b, c = (
        np.asarray(x.toarray() if hasattr(x, "toarray") else x, dtype=float) for x in (a, b, c)
    )
    if e is not None:
        e = np.asarray(e.toarray() if hasattr(e, "toarray") else e, dtype=float)
        a = np.linalg.solve(e, a)
        b = np.linalg.solve(e, b)
    d = np.zeros((c.shape[0], b.shape[1])) if d is None else np.asarray(d, dtype=float)
    return control.ss(a, b, c, d)


def _run_pymor(sys: control.StateSpace, order: int, method: str) -> Outcome:
    """pyMOR's BTReductor (square-root) or MTReductor (SAMDP, residue dominance ``which="NR"``).

    MTReductor runs with its default decomposition, SAMDP (Rommes' subspace accelerated
    dominant-pole algorithm). Its dense ``decomposition="eig"`` path is not used: in pyMOR
    2026.1.1 it drops the poles with Im < 0 without dropping their dominance values, so for
    systems with complex poles it ranks the wrong poles.

    Both reduce the stable part of ``decompose``; the unstable part is added back unchanged.
    """
    from pymor.core.logger import set_log_levels
    from pymor.models.iosys import LTIModel
    from pymor.reductors.bt import BTReductor
    from pymor.reductors.mt import MTReductor

    from sbtwb_sim.reduction import decompose

    set_log_levels({"pymor": "ERROR"})
    start = time.perf_counter()
    parts = decompose(sys)
    stable, unstable = _with_d(parts.stable, np.asarray(parts.D)), parts.unstable
    r = order - int(unstable.nstates)
    if not 0 < r < stable.nstates:
        raise ReductionError(f"{method}: stable order {r} outside 1..{stable.nstates - 1}")
    fom_model = LTIModel.from_matrices(
        np.asarray(stable.A), np.asarray(stable.B), np.asarray(stable.C), np.asarray(stable.D)
    )
    if method == "pymor-bt":
        rom = BTReductor(fom_model).reduce(r, projection="sr")
    else:
        rom = MTReductor(fom_model).reduce(r, projection="biorth", which="NR")
    reduced_stable = _to_state_space(rom)
    reduced = control.parallel(reduced_stable, unstable) if unstable.nstates else reduced_stable
    seconds = time.perf_counter() - start
    return Outcome(
        method,
        int(reduced.nstates),
        reduced,
        stable,
        reduced_stable,
        int(unstable.nstates),
        None,  # the bound then uses the HSVs of the same stable part (AB09AD)
        seconds,
    )
