"""Time every reduction method on eq. (7) and on a random system; slycot's AB09AD is the baseline.

Run: ``python bench/bench_reduction.py [--n 200] [--repeats 5]``. For each system the table gives
the median wall time of several repeats of ``sbtwb_sim.reduction.reduce`` (decomposition
included) per method, and its ratio to ``slycot.ab09ad`` (square-root balanced truncation) called
directly on the stable part, timed in the same run (ratios are robust to machine load; absolute
times are not). Progress goes to stderr, the table to stdout. BLAS runs single-threaded
(``OPENBLAS_NUM_THREADS=1`` unless set): on a shared 2-core machine, thread hand-offs otherwise
dominate the small cases and make the medians erratic.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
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
from sbtwb_sim.reduction import METHODS, decompose, reduce  # noqa: E402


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
        "--n", type=int, default=200, help="order of the random system (default 200)"
    )
    parser.add_argument("--order", type=int, default=20, help="reduced order for it (default 20)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats per timing (default 5)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    args = parser.parse_args(argv)

    r15 = controllers.load("paper_r15")
    rows = bench("eq. (7)", r15, 5, max(args.repeats, 11))
    print_table("eq. (7), order 5 (modal: nearest valid order)", r15.nstates, rows)
    rnd = random_system(args.n, 3, 2, 2, args.seed)
    rows = bench(f"random n={args.n}", rnd, args.order, args.repeats)
    print_table(f"random 2x2 system, 3 unstable poles, order {args.order}", args.n, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
