"""The frequency response and ``margins()``, measured side by side in one run.

Run: ``python bench/bench_margins.py [--repeats 5] [--points 20000] [--json]``. Two measurements:

1. **Frequency response.** :class:`sbtwb_sim.analysis.frequency.FrequencyResponse` (one
   Hessenberg reduction, then pivoted elimination vectorised over the frequencies) against the
   previous implementation, a batched dense ``numpy.linalg.solve`` of ``(j w I - H) x = b`` per
   frequency, on random stable systems of order 3, 15 and 30 at ``--points`` frequencies. The
   ratio is dense / vectorised (above 1: the new one is faster); the two agree to round-off
   (the largest relative difference is printed).
2. **margins()** on every shipped controller with the plant, and on the loop that hung the suite
   for 25 minutes before issue 13 (``HUNG_LOOP`` of tests/test_analysis_margins.py, rebuilt
   here), each as a ratio to one order-30 frequency response at 10 000 frequencies timed in the
   same run (the unit of the timing guard in the tests). Goal: at most 1 s per call on the idle
   machine.

Each timing is the best of ``--repeats`` (interleaved). Progress on stderr, figures on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import control
import numpy as np
import scipy.linalg

from sbtwb_sim import controllers
from sbtwb_sim.analysis import margins
from sbtwb_sim.analysis.frequency import FrequencyResponse
from sbtwb_sim.plant import linear_plant


def _dense(sys: control.StateSpace, w: np.ndarray) -> np.ndarray:
    """The previous evaluation: a dense complex solve per frequency, in batches of 2048."""
    A = np.asarray(sys.A, dtype=float)
    H, Q = scipy.linalg.hessenberg(A, calc_q=True)
    b = Q.T @ np.asarray(sys.B, dtype=float)[:, 0]
    c = np.asarray(sys.C, dtype=float)[0] @ Q
    n = A.shape[0]
    out = np.empty(w.size, dtype=complex)
    for s in range(0, w.size, 2048):
        ws = w[s : s + 2048]
        M = 1j * ws[:, None, None] * np.eye(n)[None] - H[None]
        x = np.linalg.solve(M, np.broadcast_to(b.astype(complex), (ws.size, n))[..., None])
        out[s : s + ws.size] = x[..., 0] @ c + float(sys.D[0, 0])
    return out


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _system(n: int, seed: int) -> control.StateSpace:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - (1.0 + math.sqrt(n)) * np.eye(n)
    return control.ss(A, rng.standard_normal((n, 1)), rng.standard_normal((1, n)), [[0.0]])


def _hung_loop() -> tuple[control.StateSpace, control.StateSpace]:
    c, s = math.cos(0.7), math.sin(0.7)
    T = np.array([[c, -s], [s, c]])
    A0 = np.array([[6.9, 1.3], [0.0, -2.0]])
    P = control.ss(T @ A0 @ T.T, (T @ [1.0, 0.0])[:, None], ([0.0, 1.0] @ T.T)[None, :], [[0.0]])
    R = control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.5]])
    return P, R


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    w = np.geomspace(1e-3, 1e5, args.points)
    rows = []
    for n in (3, 15, 30):
        print(f"frequency response, order {n} ...", file=sys.stderr, flush=True)
        sys_ = _system(n, n)
        fr = FrequencyResponse(sys_)
        new = _best(lambda: fr(w), args.repeats)  # noqa: B023
        old = _best(lambda: _dense(sys_, w), args.repeats)  # noqa: B023
        diff = float(np.max(np.abs(fr(w) - _dense(sys_, w)) / np.abs(_dense(sys_, w))))
        rows.append({"order": n, "vectorised_s": new, "dense_s": old, "ratio": old / new,
                     "max_rel_diff": diff})  # fmt: skip
    ref = FrequencyResponse(_system(30, 0))
    w10k = np.geomspace(1e-3, 1e4, 10_000)
    unit = _best(lambda: ref(w10k), args.repeats)
    plant = linear_plant()
    loops = {name: (plant, controllers.load(name)) for name in controllers.available()}
    loops["hung_loop (issue 13)"] = _hung_loop()
    mrows = []
    for name, (P, R) in loops.items():
        print(f"margins, {name} ...", file=sys.stderr, flush=True)
        t = _best(lambda: margins(P, R), args.repeats)  # noqa: B023
        mrows.append({"loop": name, "margins_s": t, "in_units": t / unit})
    if args.json:
        print(json.dumps({"frequency": rows, "unit_s": unit, "margins": mrows}, indent=2))
        return 0
    print("| order | vectorised [s] | dense [s] | dense / vectorised | max rel diff |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['order']} | {r['vectorised_s']:.4f} | {r['dense_s']:.4f} | "
              f"{r['ratio']:.1f} | {r['max_rel_diff']:.1e} |")  # fmt: skip
    print(f"\nunit: one order-30 response at 10 000 frequencies = {unit:.4f} s\n")
    print("| loop | margins() [s] | in units |")
    print("|---|---|---|")
    for r in mrows:
        print(f"| {r['loop']} | {r['margins_s']:.3f} | {r['in_units']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
