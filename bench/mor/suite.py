"""The accuracy benchmark: every model, every order, every method; one record per reduction."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import control
import numpy as np

from .hinf import (
    HSV_BOUND_METHODS,
    Reference,
    balanced_bound,
    hinf_norm,
    realisation_error,
    reference,
)
from .methods import Outcome, clear_reductors, run_nearest, stable_part
from .models import Model

__all__ = ["DEFAULT_ORDERS", "RECORD_KEYS", "choose_orders", "evaluate", "run_model"]

#: Orders (of the whole reduced system) tried on every model, before the filter of choose_orders.
DEFAULT_ORDERS = (5, 10, 20, 40)
#: A kept Hankel singular value below this fraction of the largest is numerical noise.
HSV_FLOOR = 1e-12
#: The keys of every record: the required ones, then order_requested and failure.
RECORD_KEYS = (
    "model",
    "n",
    "inputs",
    "outputs",
    "method",
    "order",
    "hinf_error",
    "bound",
    "seconds",
    "order_requested",
    "failure",
    "error_margin",
)


def choose_orders(n_unstable: int, hsv: np.ndarray, candidates: Sequence[int]) -> list[int]:
    """The candidate orders that make sense for a model.

    An order r (of the whole system) is kept when the unstable part fits (r > n_unstable), the
    stable part is really reduced (r - n_unstable < number of stable states), and the smallest kept
    Hankel singular value of the stable part is above ``HSV_FLOOR`` times the largest (past that the
    reduced model is at round-off and its error says nothing about the method).
    """
    ns = len(hsv)
    keep = []
    for r in candidates:
        rs = r - n_unstable
        if rs < 1 or rs >= ns:
            continue
        if hsv[rs - 1] < HSV_FLOOR * hsv[0]:
            continue
        keep.append(int(r))
    return keep


def evaluate(
    model: Model, outcome: Outcome, hsv: np.ndarray, requested: int, ref: Reference | None = None
) -> dict[str, Any]:
    """The record of one reduction: H-infinity error of the stable parts, bound, time.

    With a surrogate ``ref`` (large models), the error is measured against ``ref.system`` and is
    within ``ref.margin`` of the true one (recorded as ``error_margin``).
    """
    full = outcome.full_stable if ref is None else ref.system
    error_system = full - outcome.reduced_stable
    bound = None
    if outcome.method in HSV_BOUND_METHODS:
        values = outcome.hsv if outcome.hsv is not None else hsv
        bound = balanced_bound(values, outcome.order - outcome.n_unstable)
    sys = model.system
    return {
        "model": model.name,
        "n": model.n,
        "inputs": int(sys.ninputs),
        "outputs": int(sys.noutputs),
        "method": outcome.method,
        "order": outcome.order,
        "hinf_error": hinf_norm(error_system),
        "bound": bound,
        "seconds": outcome.seconds,
        "order_requested": int(requested),
        "failure": None,
        "error_margin": 0.0 if ref is None else ref.margin,
    }


def _failed(model: Model, method: str, order: int, exc: Exception) -> dict[str, Any]:
    sys = model.system
    message = exc.one_line() if hasattr(exc, "one_line") else f"{type(exc).__name__}: {exc}"
    return {
        "model": model.name,
        "n": model.n,
        "inputs": int(sys.ninputs),
        "outputs": int(sys.noutputs),
        "method": method,
        "order": None,
        "hinf_error": None,
        "bound": None,
        "seconds": None,
        "order_requested": int(order),
        "failure": message,
        "error_margin": None,
    }


def run_model(
    model: Model,
    methods: Sequence[str],
    candidates: Sequence[int] = DEFAULT_ORDERS,
    log: Callable[[str], None] = print,
    direct_max: int = 150,
    check_direct: bool = True,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Reduce one model at every sensible order with every method.

    The order is first settled with ``methods[0]`` (DPP: the order nearest the request that keeps
    complex pairs together); every other method is then asked for that order, so the methods are
    compared at equal orders (a method that cannot reach it takes its own nearest order).

    Models with more than ``direct_max`` stable states are measured against a certified surrogate
    (:func:`mor.hinf.reference`); with ``check_direct`` one of their errors is then recomputed on
    the full error system, as a check of the surrogate.

    Returns
    -------
    records : list of dict
        One record per (order, method), keys :data:`RECORD_KEYS`.
    info : dict
        ``n_unstable``, ``hsv`` (of the stable part), ``orders`` (requested), ``hinf_stable`` (norm
        of the stable part with D, the scale of the errors), ``reference_order`` and
        ``reference_margin`` (the surrogate's order and margin; n_stable and 0 when direct),
        ``direct_check`` (None, or the surrogate-measured and the direct error of one record).
    """
    stable, n_u = stable_part(model.system)
    hsv, ref = reference(stable, direct_max=direct_max)
    orders = choose_orders(n_u, hsv, candidates)
    info: dict[str, Any] = {
        "dpp_realisation_error": _dpp_realisation_error(stable) if "dpp" in methods else None,
        "n_unstable": n_u,
        "hsv": hsv,
        "orders": orders,
        "hinf_stable": hinf_norm(ref.system),
        "reference_order": ref.order,
        "reference_margin": ref.margin,
        "direct_check": None,
    }
    if ref.order < stable.nstates:
        log(
            f"{model.name}: errors measured against the balanced truncation of order {ref.order} "
            f"of the stable part, within {ref.margin:.1e} of the true ones"
        )
    surrogate = ref if ref.order < stable.nstates else None
    log(
        f"{model.name}: n = {model.n}, {model.system.ninputs} x {model.system.noutputs}, "
        f"{n_u} unstable poles kept, orders {orders}"
    )
    records: list[dict[str, Any]] = []
    done: set[int] = set()
    for requested in orders:
        lead = _one(model, methods[0], requested, requested, hsv, log, surrogate)
        target = requested if lead["order"] is None else lead["order"]
        if target in done:
            log(f"  {model.name}: order {requested} -> {target}, already benchmarked")
            continue
        done.add(target)
        records.append(lead)
        for method in methods[1:]:
            records.append(_one(model, method, target, requested, hsv, log, surrogate))
    if surrogate is not None and check_direct:
        info["direct_check"] = _direct_check(model, records, stable, log)
    clear_reductors()
    return records, info


def _dpp_realisation_error(stable: Any) -> float | None:
    """How far DPP's realisation (steps 2-4 at full order, real) is from the stable part."""
    from sbtwb_sim.reduction import dpp

    d = np.asarray(stable.D)
    try:
        o = dpp.prepare(control.ss(stable.A, stable.B, stable.C, np.zeros_like(d)))
        red = dpp.truncate(o, o.cuts[-1])
    except Exception:
        return None
    return realisation_error(stable, control.ss(red.A, red.B, red.C, d))


def _direct_check(
    model: Model, records: list[dict[str, Any]], stable: Any, log: Callable[[str], None]
) -> dict[str, Any] | None:
    """Recompute one surrogate-measured error directly (AB13DD on the full error system)."""
    hit = [r for r in records if r["method"] == "balanced" and r["failure"] is None]
    if not hit:
        return None
    rec = hit[0]  # the lowest order: the largest error, the smallest error system
    outcome = run_nearest(model.system, rec["order"], "balanced")
    start = time.perf_counter()
    direct = hinf_norm(stable - outcome.reduced_stable)
    seconds = time.perf_counter() - start
    log(
        f"  {model.name}: direct AB13DD check, balanced r={rec['order']}: {direct:.6e} "
        f"against {rec['hinf_error']:.6e} (margin {rec['error_margin']:.1e}), {seconds:.1f} s"
    )
    return {
        "method": "balanced",
        "order": rec["order"],
        "direct": direct,
        "surrogate": rec["hinf_error"],
        "margin": rec["error_margin"],
        "seconds": seconds,
    }


def _one(
    model: Model,
    method: str,
    target: int,
    requested: int,
    hsv: np.ndarray,
    log: Callable[[str], None],
    ref: Reference | None = None,
) -> dict[str, Any]:
    """One reduction and its record; a method that fails gives a record saying why."""
    start = time.perf_counter()
    try:
        outcome = run_nearest(model.system, target, method)
        record = evaluate(model, outcome, hsv, requested, ref)
    except Exception as exc:  # a method failing is a result, not a crash
        record = _failed(model, method, requested, exc)
        log(f"  {model.name} {method:9s} r={target:3d}: FAILED {record['failure']}")
        return record
    took = time.perf_counter() - start
    bound = "" if record["bound"] is None else f" bound {record['bound']:.3e}"
    log(
        f"  {model.name} {method:9s} r={record['order']:3d}: err {record['hinf_error']:.3e}"
        f"{bound}  reduce {record['seconds']:.3f} s (with error {took:.2f} s)"
    )
    return record
