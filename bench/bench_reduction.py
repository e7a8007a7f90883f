"""Time every reduction method on eq. (7) and random systems, and what the reductors' cache saves.

Run: ``python bench/bench_reduction.py [--n 200] [--repeats 5] [--section all|methods|cache]
[--json]``.

``methods``: for eq. (7) and a random system with unstable poles, the median wall time of
several repeats of ``sbtwb_sim.reduction.reduce`` (decomposition included) per method, and its
ratio to ``slycot.ab09ad`` (square-root balanced truncation) called directly on the stable part,
timed in the same run.

``cache``: on a random *stable* system of ``--n`` states, per method, side by side at each of
several orders: a fresh ``reduce(sys, r, method)`` and ``red.reduce(r)`` on one
``red = Reductor(sys, method)`` that has already reduced once (to another order), so the cached
call never repeats an order it has seen. The ratio is the median of the cached calls over the
median of the fresh ones.

Ratios are robust to machine load; absolute times are not. Progress goes to stderr, the tables
(or with ``--json`` one JSON document) to stdout. BLAS runs single-threaded
(``OPENBLAS_NUM_THREADS=1`` unless set): on a shared 2-core machine, thread hand-offs otherwise
dominate the small cases and make the medians erratic.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
import slycot  # noqa: E402

from sbtwb_sim import controllers  # noqa: E402
from sbtwb_sim.errors import ReductionError  # noqa: E402
from sbtwb_sim.reduction import METHODS, Reductor, decompose, reduce  # noqa: E402


def random_system(n: int, n_unstable: int, m: int, p: int, seed: int) -> control.StateSpace:
    """A random n-th order system: random block-diagonal poles, a random orthogonal similarity.

    Stable poles: real parts log-uniform in [-100, -0.1], half of them in complex pairs; the
    unstable ones real in [0.5, 5].
    """
    rng = np.random.default_rng(seed)
    blocks = []
    k = 0
    n_stable = n - n_unstable
    while k < n_stable:
        re = -(10.0 ** rng.uniform(-1, 2))
        if n_stable - k >= 2 and rng.random() < 0.5:
            im = abs(re) * rng.uniform(0.1, 3.0)
            blocks.append(np.array([[re, im], [-im, re]]))
            k += 2
        else:
            blocks.append(np.array([[re]]))
            k += 1
    blocks += [np.array([[x]]) for x in rng.uniform(0.5, 5.0, n_unstable)]
    A = scipy.linalg.block_diag(*blocks)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return control.ss(
        Q @ A @ Q.T, rng.standard_normal((n, m)), rng.standard_normal((p, n)), np.zeros((p, m))
    )


def median_time(func: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def valid_order(sys: control.StateSpace, order: int, method: str) -> int:
    """``order``, or the nearest valid one when a pole-preserving method would split a pair."""
    for candidate in (order, order - 1, order + 1):
        try:
            reduce(sys, candidate, method)
            return candidate
        except ReductionError:
            continue
    raise SystemExit(f"{method}: no valid order near {order}")


def bench(
    label: str, system: control.StateSpace, order: int, repeats: int
) -> list[tuple[str, int, float]]:
    dec = decompose(system)
    st = dec.stable
    n_s, m, p = st.nstates, st.ninputs, st.noutputs
    r = order - dec.n_unstable
    A, B, C = (np.asarray(getattr(st, k)) for k in "ABC")

    def baseline() -> object:
        return slycot.ab09ad("C", "B", "N", n_s, m, p, A.copy(), B.copy(), C.copy(), nr=r, tol=0.0)

    rows = []
    print(
        f"[{label}] baseline ab09ad on the stable part ({n_s} states) ...",
        file=sys.stderr,
        flush=True,
    )
    rows.append(("ab09ad (baseline)", order, median_time(baseline, repeats)))
    print(f"[{label}] decompose ...", file=sys.stderr, flush=True)
    rows.append(("decompose only", dec.n_unstable, median_time(lambda: decompose(system), repeats)))
    for method in METHODS:
        o = valid_order(system, order, method)
        print(f"[{label}] {method} at order {o} ...", file=sys.stderr, flush=True)
        rows.append(
            (method, o, median_time(lambda o=o, method=method: reduce(system, o, method), repeats))
        )
    return rows


def valid_orders(red: Reductor, wanted: list[int]) -> list[int]:
    """For each wanted order the nearest valid one (pairs not split), distinct, in order."""
    out: list[int] = []
    for order in wanted:
        for candidate in (order, order - 1, order + 1, order - 2, order + 2):
            if candidate in out:
                continue
            try:
                red.reduce(candidate)
            except ReductionError:
                continue
            out.append(candidate)
            break
    return out


def timed(func: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    func()
    return time.perf_counter() - t0


def bench_cache(system: control.StateSpace, first: int, wanted: list[int]) -> list[dict]:
    """Fresh ``reduce`` against further calls of one reductor, side by side, per method."""
    rows = []
    for method in METHODS:
        probe = Reductor(system, method)
        orders = valid_orders(probe, [first, *wanted])
        first_order, orders = orders[0], orders[1:]
        print(f"[cache] {method} at orders {orders} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        red = Reductor(system, method)
        red.reduce(first_order)
        first_s = time.perf_counter() - t0
        fresh, further = [], []
        for o in orders:
            fresh.append(timed(lambda o=o, method=method: reduce(system, o, method)))
            further.append(timed(lambda o=o, red=red: red.reduce(o)))
        rows.append(
            {
                "method": method,
                "first_order": first_order,
                "orders": orders,
                "first_ms": 1e3 * first_s,
                "fresh_ms": 1e3 * statistics.median(fresh),
                "further_ms": 1e3 * statistics.median(further),
                "further_max_ms": 1e3 * max(further),
                "ratio": statistics.median(further) / statistics.median(fresh),
                "fresh_each_ms": [1e3 * t for t in fresh],
                "further_each_ms": [1e3 * t for t in further],
            }
        )
    return rows


def print_cache_table(n: int, rows: list[dict]) -> None:
    print(f"\n### Cached reductor against fresh reduce (random stable 2x2 system, n = {n})\n")
    print("| method | orders | fresh reduce [ms] | first call [ms] | further call [ms] | ratio |")
    print("|---|---|---:|---:|---:|---:|")
    for row in rows:
        orders = ", ".join(str(o) for o in row["orders"])
        print(
            f"| {row['method']} | {orders} | {row['fresh_ms']:.2f} | {row['first_ms']:.2f} | "
            f"{row['further_ms']:.2f} | {row['ratio']:.3f} |"
        )


def print_table(label: str, n: int, rows: list[tuple[str, int, float]]) -> None:
    base = rows[0][2]
    print(f"\n### {label} (n = {n})\n")
    print("| method | order | median time [ms] | ratio to ab09ad |")
    print("|---|---:|---:|---:|")
    for method, order, t in rows:
        print(f"| {method} | {order} | {1e3 * t:.3f} | {t / base:.2f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--n", type=int, default=200, help="order of the random systems (default 200)"
    )
    parser.add_argument("--order", type=int, default=20, help="reduced order for it (default 20)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats per timing (default 5)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument(
        "--section", choices=("all", "methods", "cache"), default="all", help="what to time"
    )
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = parser.parse_args(argv)

    doc: dict = {"n": args.n, "seed": args.seed}
    if args.section in ("all", "methods"):
        r15 = controllers.load("paper_r15")
        eq7 = bench("eq. (7)", r15, 5, max(args.repeats, 11))
        rnd = random_system(args.n, 3, 2, 2, args.seed)
        rows = bench(f"random n={args.n}", rnd, args.order, args.repeats)
        doc["methods"] = {
            "eq7": [{"method": m, "order": o, "median_s": t} for m, o, t in eq7],
            "random": [{"method": m, "order": o, "median_s": t} for m, o, t in rows],
        }
        if not args.json:
            print_table("eq. (7), order 5 (modal: nearest valid order)", r15.nstates, eq7)
            print_table(f"random 2x2 system, 3 unstable poles, order {args.order}", args.n, rows)
    if args.section in ("all", "cache"):
        stable = random_system(args.n, 0, 2, 2, args.seed)
        wanted = [max(1, round(args.n * f)) for f in (0.05, 0.1, 0.2, 0.3, 0.4)]
        doc["cache"] = bench_cache(stable, max(1, round(args.n * 0.075)), wanted)
        if not args.json:
            print_cache_table(args.n, doc["cache"])
    if args.json:
        print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
