"""How much DPP's Step 3 depends on what the paper does not fix: starting order, coordinates.

Three measurements on eq. (7), each judged twice: by the linear closed-loop verdict
(:func:`sbtwb_sim.analysis.verdict`) and by the MuJoCo bicycle released from 1 deg with the
unlimited supply (:func:`sbtwb_sim.loop.simulate`, outcome ``"balanced"``).

- ``step3_start_order``: ``M`` seeded random starting orders of the complex triangular
  realisation (random permutations of the diagonal applied by LAPACK ``ztrexc`` moves before Step
  3). The kept part of a DPP truncation depends only on the *set* of kept poles, so the reduced
  controllers are identified by that set: linear verdicts first, MuJoCo once per distinct set.
- ``front_variant``: ``method="dpp-front"`` (each candidate's index as if it were at the front),
  which does not depend on the starting order.
- ``coordinate_invariance``: 20 random orthogonal changes of coordinates of eq. (7)'s state
  (:func:`scipy.stats.ortho_group`, seeds 0-19), reduced with ``method="dpp"`` (Step 2.1 on the
  controller-Hessenberg form: invariant in theory) and, under ``"given_coordinates"``, with
  ``coordinates="given"`` (``zgees`` on Step 1's real Schur form in those coordinates).

Nothing is tuned: the default starting order is whatever ``zgees`` returns for the stable part's
controller-Hessenberg form (:func:`sbtwb_sim.reduction.dpp.starting_form`); the random starting
orders are permutations of it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import control
import numpy as np
import scipy.stats

from ..analysis import verdict
from ..controllers import load_spec
from ..errors import ReductionError
from ..loop import simulate
from ..reduction import Reductor
from ..settings import LoopSettings
from ..sim.config import SimConfig
from .table2 import TOLERANCE, compare

__all__ = [
    "COORDINATE_SEEDS",
    "ORDERS",
    "START_ORDERS",
    "START_SEED",
    "coordinate_invariance",
    "front_variant",
    "start_order_study",
]

START_ORDERS = 200
"""``M``: the number of random starting orders."""

START_SEED = 0
"""Seed of ``numpy.random.default_rng`` for the starting orders."""

COORDINATE_SEEDS = tuple(range(20))
"""Seeds of ``scipy.stats.ortho_group`` for the coordinate changes."""

ORDERS = (4, 5)
"""The orders judged (Table II's 4 and 5)."""

UNCHANGED_TOL = 1e-6
"""Largest max |G_q - G| / |G| counted as the same transfer function (well above the round-off
by which balanced truncation, invariant in theory, differs across these coordinates)."""

THETA0_DEG = 1.0
"""The MuJoCo release tilt [deg] (the paper's pi/180)."""

_W = np.logspace(-2, 3, 200)


def _key(res: Any) -> tuple[tuple[float, float], ...]:
    """The set of kept stable poles (a pair once), rounded: identifies a DPP truncation."""
    kept, total = [], 0
    poles = [] if res.index_poles is None else list(res.index_poles)
    for p in poles:
        if total >= res.stable_order_kept:
            break
        kept.append((round(float(p.real), 6), round(abs(float(p.imag)), 6)))
        total += 1 if p.imag == 0 else 2
    return tuple(sorted(kept))


def _pole(key_item: tuple[float, float]) -> complex:
    return complex(key_item[0], key_item[1])


class _Judge:
    """Linear verdicts and MuJoCo outcomes, once per distinct controller."""

    def __init__(self, plant: control.StateSpace, mujoco: bool) -> None:
        self.plant = plant
        self.mujoco = mujoco
        self.linear: dict[Any, str] = {}
        self.sim: dict[Any, str] = {}

    def __call__(self, key: Any, system: control.StateSpace) -> tuple[str, str | None]:
        if key not in self.linear:
            self.linear[key] = verdict(self.plant, system).label
        if self.mujoco and key not in self.sim:
            run = simulate(
                SimConfig(theta0_deg=THETA0_DEG, loop=LoopSettings(supply_v=None)),
                system,
                name="dpp",
            )
            self.sim[key] = run.outcome
        return self.linear[key], self.sim.get(key)


def _fractions(labels: list[str | None], target: str, m: int) -> float | None:
    if not m or all(x is None for x in labels):
        return None
    return sum(1 for x in labels if x == target) / m


def start_order_study(
    full: control.StateSpace,
    plant: control.StateSpace,
    *,
    m: int = START_ORDERS,
    seed: int = START_SEED,
    mujoco: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """DPP at orders 4 and 5 over ``m`` seeded random starting orders (module docstring)."""
    base = Reductor(full, "dpp")
    n_s = base.decomposition.n_stable
    rng = np.random.default_rng(seed)
    judge = _Judge(plant, mujoco)
    firsts: Counter[complex] = Counter()
    per_order: dict[int, dict[str, Any]] = {
        r: {"linear": [], "mujoco": [], "kept": Counter(), "not_producible": 0} for r in ORDERS
    }
    for i in range(m):
        red = Reductor(full, "dpp", start=rng.permutation(n_s))
        prep = red.ordering
        p0 = complex(prep.poles[0])
        firsts[complex(round(p0.real, 4), round(abs(p0.imag), 4))] += 1
        for r in ORDERS:
            slot = per_order[r]
            try:
                res = red.reduce_detailed(r)
            except ReductionError:
                slot["not_producible"] += 1
                slot["linear"].append(None)
                slot["mujoco"].append(None)
                continue
            key = _key(res)
            lin, sim = judge(key, res.system)
            slot["kept"][key] += 1
            slot["linear"].append(lin)
            slot["mujoco"].append(sim)
        if progress and (i + 1) % 50 == 0:
            progress(f"  starting orders: {i + 1}/{m}")
    out: dict[str, Any] = {
        "m": m,
        "seed": seed,
        "permutation": "numpy.random.default_rng(seed).permutation(n_stable), applied by ztrexc",
        "first_pick_frequency": {
            _label(p): c / m for p, c in sorted(firsts.items(), key=lambda t: -t[1])
        },
        "distinct_controllers": len(judge.linear),
        "mujoco_runs": len(judge.sim),
    }
    for r in ORDERS:
        slot = per_order[r]
        out[f"order{r}_stable_fraction"] = _fractions(slot["linear"], "stable", m)
        out[f"order{r}_mujoco_balance_fraction"] = _fractions(slot["mujoco"], "balanced", m)
        out[f"order{r}_not_producible_fraction"] = slot["not_producible"] / m if m else None
        out[f"order{r}_kept_sets"] = [
            {
                "kept_stable_poles": [_pole(k) for k in key],
                "fraction": c / m,
                "verdict": judge.linear[key],
                "mujoco": judge.sim.get(key),
            }
            for key, c in sorted(slot["kept"].items(), key=lambda t: -t[1])
        ]
    return out


def _label(p: complex) -> str:
    return f"{p.real:.4g}" if p.imag == 0 else f"{p.real:.4g}+-{p.imag:.4g}j"


def front_variant(
    full: control.StateSpace, plant: control.StateSpace, *, mujoco: bool = True
) -> dict[str, Any]:
    """``dpp-front`` at orders 4 and 5: the poles it keeps and their verdicts."""
    judge = _Judge(plant, mujoco)
    out: dict[str, Any] = {"method": "dpp-front"}
    red = Reductor(full, "dpp-front")
    out["ranking"] = [
        {"pole": complex(p), "index": float(x)}
        for p, x in zip(red.ordering.poles, red.indices, strict=True)
    ]
    for r in ORDERS:
        try:
            res = red.reduce_detailed(r)
        except ReductionError as exc:
            out[f"order{r}"] = {"available": False, "error": exc.one_line()}
            continue
        key = _key(res)
        lin, sim = judge(key, res.system)
        out[f"order{r}"] = {
            "available": True,
            "kept_stable_poles": [_pole(k) for k in key],
            "verdict": lin,
            "mujoco": sim,
        }
    return out


def _max_rel_diff(a: control.StateSpace, b: control.StateSpace) -> float:
    ga = np.array([a(1j * w).item() for w in _W])
    gb = np.array([b(1j * w).item() for w in _W])
    return float(np.max(np.abs(ga - gb) / np.abs(gb)))


def _one_coordinates(
    systems: list[tuple[int, control.StateSpace]],
    reference: dict[int, control.StateSpace | None],
    judge: _Judge,
    coordinates: str,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """DPP at orders 4 and 5 on each system with Step 2.1 in ``coordinates``."""
    firsts: Counter[str] = Counter()
    rows = []
    per_order: dict[int, dict[str, list[Any]]] = {
        r: {"linear": [], "mujoco": [], "diff": [], "table2": []} for r in ORDERS
    }
    n_unstable = []
    for seed, sys in systems:
        red = Reductor(sys, "dpp", coordinates=coordinates)
        n_unstable.append(red.decomposition.n_unstable)
        prep = red.ordering
        first = _label(complex(round(prep.poles[0].real, 4), round(abs(prep.poles[0].imag), 4)))
        firsts[first] += 1
        row: dict[str, Any] = {"seed": seed, "n_unstable": red.decomposition.n_unstable}
        row["first_pick"] = first
        for r in ORDERS:
            slot = per_order[r]
            try:
                res = red.reduce_detailed(r)
            except ReductionError as exc:
                row[f"order{r}"] = {"available": False, "error": exc.one_line()}
                slot["linear"].append(None)
                slot["mujoco"].append(None)
                continue
            key = _key(res)
            lin, sim = judge(key, res.system)
            ref = reference[r]
            diff = None if ref is None else _max_rel_diff(res.system, ref)
            slot["linear"].append(lin)
            slot["mujoco"].append(sim)
            if diff is not None:
                slot["diff"].append(diff)
            table = compare(load_spec(f"paper_dpp{r}"), res.system, f"dpp:{r}", None)
            slot["table2"].append(table.max_rel_dev)
            row[f"order{r}"] = {
                "available": True,
                "kept_stable_poles": [_pole(k) for k in key],
                "verdict": lin,
                "mujoco": sim,
                "max_rel_tf_difference": diff,
                "table2_max_rel_dev": table.max_rel_dev,
            }
        rows.append(row)
    m = len(systems)
    out: dict[str, Any] = {
        "coordinates": coordinates,
        "n_unstable": n_unstable,
        "first_pick_frequency": {k: c / m for k, c in sorted(firsts.items(), key=lambda t: -t[1])},
    }
    for r in ORDERS:
        slot = per_order[r]
        out[f"order{r}_stable_fraction"] = _fractions(slot["linear"], "stable", m)
        out[f"order{r}_mujoco_balance_fraction"] = _fractions(slot["mujoco"], "balanced", m)
        out[f"order{r}_not_producible_fraction"] = (
            sum(1 for x in slot["linear"] if x is None) / m if m else None
        )
        diffs = slot["diff"]
        out[f"order{r}_median_rel_tf_difference"] = float(np.median(diffs)) if diffs else None
        out[f"order{r}_max_rel_tf_difference"] = float(np.max(diffs)) if diffs else None
        out[f"order{r}_unchanged_fraction"] = (
            sum(1 for d in diffs if d < UNCHANGED_TOL) / m if diffs else None
        )
        devs = [d for d in slot["table2"] if d is not None]
        out[f"order{r}_table2_within_fraction"] = (
            sum(1 for d in devs if d <= TOLERANCE) / m if m else None
        )
        out[f"order{r}_table2_max_rel_dev"] = max(devs) if devs else None
    return out, rows


def coordinate_invariance(
    full: control.StateSpace,
    plant: control.StateSpace,
    *,
    seeds: tuple[int, ...] = COORDINATE_SEEDS,
    mujoco: bool = True,
) -> dict[str, Any]:
    """``dpp`` at orders 4 and 5 in random orthogonal coordinates of eq. (7).

    The default (``coordinates="hessenberg"``) at the top level, compared with the reduction of
    eq. (7) as loaded; the same with ``coordinates="given"`` under ``"given_coordinates"``,
    compared with the given-coordinates reduction of eq. (7) as loaded (the cascade).
    """
    A, B, C, D = (np.asarray(getattr(full, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    judge = _Judge(plant, mujoco)
    systems = []
    for seed in seeds:
        Q = scipy.stats.ortho_group.rvs(n, random_state=seed)
        systems.append((seed, control.ss(Q @ A @ Q.T, Q @ B, C @ Q.T, D)))
    results = {}
    for coordinates in ("hessenberg", "given"):
        reference: dict[int, control.StateSpace | None] = {}
        for r in ORDERS:
            try:
                reference[r] = Reductor(full, "dpp", coordinates=coordinates).reduce(r)
            except ReductionError:
                reference[r] = None
        results[coordinates] = _one_coordinates(systems, reference, judge, coordinates)
    out, rows = results["hessenberg"]
    out = {"seeds": list(seeds), **out, "rows": rows}
    given, given_rows = results["given"]
    out["given_coordinates"] = {**given, "rows": given_rows}
    out["unchanged_tol"] = UNCHANGED_TOL
    out["mujoco_runs"] = len(judge.sim)
    return out
