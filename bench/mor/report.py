"""report.md and the PNG figures of the benchmark, from the records alone (no number typed in)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .hinf import HSV_BOUND_METHODS
from .scaling import BASELINE, FIT_FROM, fit_exponent

__all__ = ["dpp_vs_balanced", "plot_errors", "plot_scaling", "render", "scaling_summary"]


#: The size at which the time goal compares DPP with AB09AD (issue: n = 1000).
GOAL_N = 1000


def _fmt(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}e}"


def _ok(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in records if r["failure"] is None and r["hinf_error"] is not None]


def dpp_vs_balanced(records: list[dict[str, Any]], method: str = "dpp") -> list[dict[str, Any]]:
    """DPP's (or ``method``'s) error over balanced truncation's, where both ran."""
    bt = {
        (r["model"], r["order"]): r["hinf_error"] for r in _ok(records) if r["method"] == "balanced"
    }
    rows = []
    for r in _ok(records):
        if r["method"] != method:
            continue
        ref = bt.get((r["model"], r["order"]))
        if ref is None or ref <= 0.0:
            continue
        rows.append(
            {
                "model": r["model"],
                "order": r["order"],
                "dpp": r["hinf_error"],
                "balanced": ref,
                "ratio": r["hinf_error"] / ref,
            }
        )
    return rows


def scaling_summary(scaling: list[dict[str, Any]]) -> dict[str, Any]:
    """Fitted exponents per (family, method) and DPP's time over AB09AD's at n = 1000."""
    exponents: dict[str, dict[str, float | None]] = {}
    times: dict[tuple[str, str], dict[int, float]] = {}
    for rec in scaling:
        if rec["seconds"] is not None:
            times.setdefault((rec["family"], rec["method"]), {})[rec["n"]] = rec["seconds"]
    for (family, method), by_n in times.items():
        exponents.setdefault(family, {})[method] = fit_exponent(sorted(by_n.items()))
    ratios = {}
    for family in exponents:
        base = times.get((family, BASELINE), {})
        dpp = times.get((family, "dpp"), {})
        if GOAL_N in base and GOAL_N in dpp:
            ratios[family] = {
                "n": GOAL_N,
                "dpp": dpp[GOAL_N],
                "baseline": base[GOAL_N],
                "ratio": dpp[GOAL_N] / base[GOAL_N],
            }
        else:  # DPP did not produce a result at the goal's size: the goal is not reached
            ran = sorted(dpp)
            ratios[family] = {
                "n": GOAL_N,
                "dpp": None,
                "baseline": base.get(GOAL_N),
                "ratio": None,
                "largest_n_run": ran[-1] if ran else None,
            }
    return {"exponents": exponents, "times": times, "dpp_over_baseline": ratios}


def plot_errors(records: list[dict[str, Any]], model: str, path: Path) -> None:
    """Error against order for one model, every method, and the balanced-truncation bound."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in _ok(records) if r["model"] == model]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for method in methods:
        pts = sorted((r["order"], r["hinf_error"]) for r in rows if r["method"] == method)
        ax.semilogy(*zip(*pts, strict=True), marker="o", label=method)
    bound = sorted(
        (r["order"], r["bound"]) for r in rows if r["method"] == "balanced" and r["bound"]
    )
    if bound:
        ax.semilogy(*zip(*bound, strict=True), "k--", label="2 sum discarded HSV")
    ax.set_xlabel("order of the reduced system (unstable part included)")
    ax.set_ylabel("H-infinity norm of the error")
    ax.set_title(f"{model}: error against order")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_scaling(scaling: list[dict[str, Any]], path: Path) -> None:
    """Reduction time against n, log-log, one panel per family, fitted exponent in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = scaling_summary(scaling)
    families = list(dict.fromkeys(r["family"] for r in scaling))
    fig, axes = plt.subplots(1, len(families), figsize=(6.0 * len(families), 4.5), squeeze=False)
    for ax, family in zip(axes[0], families, strict=True):
        for (fam, method), by_n in summary["times"].items():
            if fam != family:
                continue
            ns = sorted(by_n)
            p = summary["exponents"][family].get(method)
            label = f"{method} (n^{p:.2f})" if p is not None else method
            ax.loglog(ns, [by_n[n] for n in ns], marker="o", label=label)
        ax.set_xlabel("n (states)")
        ax.set_ylabel("wall time of the reduction [s]")
        ax.set_title(f"{family} systems, order 10; exponent fitted on n >= {FIT_FROM}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _model_table(records: list[dict[str, Any]], model: str) -> list[str]:
    rows = [r for r in records if r["model"] == model]
    orders = sorted({r["order"] for r in rows if r["order"] is not None})
    methods = list(dict.fromkeys(r["method"] for r in rows))
    head = "| method | " + " | ".join(f"r = {o}" for o in orders) + " |"
    lines = [head, "|---|" + "---|" * len(orders)]
    for method in methods:
        cells = []
        for o in orders:
            hit = [r for r in rows if r["method"] == method and r["order"] == o]
            if not hit:
                cells.append("")
                continue
            r = hit[0]
            cell = _fmt(r["hinf_error"])
            if r["bound"] is not None:
                cell += f" (bound {_fmt(r['bound'], 2)})"
            cell += f", {r['seconds']:.3f} s"
            cells.append(cell)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    for r in rows:
        if r["failure"]:
            lines.append("")
            lines.append(f"- {r['method']} at order {r['order_requested']} failed: {r['failure']}")
    lines.append("")
    for requested in dict.fromkeys(r["order_requested"] for r in rows):
        here = [r for r in rows if r["order_requested"] == requested and r["order"] is not None]
        if not here:
            continue
        lead = here[0]
        if lead["order"] != requested:
            lines.append(
                f"- Order {requested} would split a complex pair ({lead['method']}); order "
                f"{lead['order']} used."
            )
        for r in here[1:]:
            if r["order"] != lead["order"]:
                lines.append(f"  - {r['method']}: order {r['order']}, the nearest it can reach.")
    return lines


def render(
    records: list[dict[str, Any]],
    infos: dict[str, dict[str, Any]],
    scaling: list[dict[str, Any]],
    meta: dict[str, Any],
    figures: dict[str, str],
) -> str:
    """The markdown report."""
    out: list[str] = ["# Model reduction on the standard benchmarks", ""]
    out += [
        f"Generated by `python bench/mor_benchmarks.py --out {meta['out']}` on {meta['date']} "
        f"({meta['cpus']} CPUs; python-control {meta['control']}, slycot {meta['slycot']}, "
        f"pyMOR {meta['pymor'] or 'not installed'}). Total run time "
        f"{meta['total_seconds']:.0f} s (accuracy part {meta['suite_seconds']:.0f} s, scaling "
        f"part {meta['scaling_seconds']:.0f} s).",
        "",
        "## How the numbers are computed",
        "",
        "- **Error**: every method keeps the unstable part (poles in the right half-plane, on the "
        "imaginary axis or within the relative band `sbtwb_sim.reduction.DEFAULT_BAND` of it) "
        "exactly, so G - G_r = (G_s + D) - (G_rs + D_r): the unstable parts cancel. The error is "
        "the H-infinity norm of that difference of the stable parts, computed by python-control's "
        "`linfnorm` (SLICOT AB13DD, relative tolerance 1e-10). The stable parts come from "
        "`sbtwb_sim.reduction.decompose` of the full and of the reduced system; the run checks "
        "that both have the same number of unstable poles.",
        "- **Bounds**: `bound` = 2 x (sum of the discarded Hankel singular values of the stable "
        "part, counted per state, as the method reports them). It is the a-priori bound of "
        "balanced truncation (`balanced`, `pymor-bt`), which also holds for `schur` (same transfer "
        "function) and `spa` (singular perturbation). For `hankel` Glover's bound is the sum "
        "(once, not twice) of the discarded values for the best constant term D0 added to the "
        "approximant; the module keeps D instead, and then 2 x the sum is what holds, so that is "
        "the bound listed. DPP, modal truncation and pyMOR's modal truncation have no a-priori "
        "bound (`bound` null).",
        "- **Time**: wall time of one `reduce_detailed` call (decomposition included); pyMOR: "
        "`decompose`, the reductor on the stable part, and adding the unstable part back.",
        "- **Orders**: the candidates "
        f"{list(meta['candidates'])} (and {list(meta['eq7_orders'])} for eq. (7)), kept when "
        "the stable part is really reduced and its smallest kept Hankel singular value is above "
        f"{meta['hsv_floor']:g} x the largest. DPP settles the order (the nearest that keeps "
        "complex pairs together); the other methods are run at that order.",
        "",
        "## Models",
        "",
        "| model | n | inputs x outputs | unstable poles kept | norm of G_s + D | orders "
        "| errors measured against | DPP step 2 check | source |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, info in infos.items():
        if info["reference_order"] >= info["n_stable"]:
            against = "the stable part (direct)"
        else:
            against = (
                f"its balanced truncation of order {info['reference_order']}, within "
                f"{info['reference_margin']:.1e}"
            )
        out.append(
            f"| {name} | {info['n']} | {info['inputs']} x {info['outputs']} | "
            f"{info['n_unstable']} | {_fmt(info['hinf_stable'])} | {info['orders']} | "
            f"{against} | {_fmt(info['dpp_realisation_error'], 1)} | {info['source']} |"
        )
    out += [
        "",
        "*DPP step 2 check*: max |G_s(jw) - G_t(jw)| / max |G_s(jw)| over 40 frequencies, "
        "G_t being DPP's full-order result (`sbtwb_sim.reduction.dpp`: Step 2.1 on the stable "
        "part's controller-Hessenberg form; Step 2 by the output-normal closed form for one "
        "output and column by column (the recursive route) for several, no R^-1 formed in "
        "either; then Steps 3 and 4 at full order, real). It should be round-off; where it is "
        "not, DPP's ranking and truncation work on an inaccurate realisation.",
    ]
    out += _surrogate_note(infos)
    out += ["", "## Errors, bounds and times", ""]
    out.append(
        "Each cell: H-infinity norm of the error (bound where one applies), wall time of the "
        "reduction."
    )
    for name in infos:
        out += ["", f"### {name}", ""]
        out += _model_table(records, name)
        if name in figures:
            out += ["", f"![{name}]({figures[name]})"]
    out += _bound_check(records)
    out += _goal_accuracy(records, {k: v["hinf_stable"] for k, v in infos.items()})
    out += _goal_time(scaling)
    out += ["", "`results.json` holds every record; `scaling.json` every timing."]
    return "\n".join(out) + "\n"


def _surrogate_note(infos: dict[str, dict[str, Any]]) -> list[str]:
    big = {k: v for k, v in infos.items() if v["reference_order"] < v["n_stable"]}
    if not big:
        return []
    out = [
        "",
        "For the models above 150 states, AB13DD on the full (n + r)-state error system takes "
        "seconds (n = 348) to a minute (n = 1006) per record on this shared machine, too slow "
        "for every record. Their errors are measured against G_k, the balanced truncation "
        "(AB09AD) of the stable part at the smallest order k with 2 x sum_{i>k} sigma_i below "
        "1e-12 sigma_1 (numerically: the minimal realisation): by the triangle "
        "inequality | ||G_s - G_r|| - ||G_k - G_r|| | <= ||G_s - G_k|| <= that margin, recorded "
        "per record as `error_margin` (0 for the direct ones).",
    ]
    for name, info in big.items():
        chk = info["direct_check"]
        if chk:
            diff = abs(chk["direct"] - chk["surrogate"])
            out.append(
                f"Check on {name}: {chk['method']} at order {chk['order']}, AB13DD on the full "
                f"error system gives {chk['direct']:.10e} ({chk['seconds']:.0f} s), against G_k "
                f"{chk['surrogate']:.10e}: difference {diff:.1e}, margin {chk['margin']:.1e}."
            )
    return out


def _bound_check(records: list[dict[str, Any]]) -> list[str]:
    rows = [r for r in _ok(records) if r["method"] in HSV_BOUND_METHODS and r["bound"] is not None]
    out = ["", "## Errors against the bounds", ""]
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        over = [r for r in mine if r["hinf_error"] > r["bound"]]
        worst = max(r["hinf_error"] / r["bound"] for r in mine if r["bound"] > 0)
        line = (
            f"- {method}: {len(mine) - len(over)} of {len(mine)} errors under the bound; largest "
            f"error / bound {worst:.3f}."
        )
        if over:
            line += " Over: " + ", ".join(f"{r['model']} r={r['order']}" for r in over) + "."
        out.append(line)
    return out


def _goal_accuracy(
    records: list[dict[str, Any]], norms: dict[str, float] | None = None
) -> list[str]:
    out: list[str] = []
    for method, title in (("dpp", "DPP (as printed)"), ("dpp-real", "dpp-real (real blocks)")):
        out += _goal_accuracy_one(records, norms, method, title)
    out += _failures_by_method(records)
    return out


def _failures_by_method(records: list[dict[str, Any]]) -> list[str]:
    """How many reductions each DPP variant and balanced truncation refused, and where."""
    out = ["", "## Refusals: DPP as printed, dpp-real and balanced truncation", ""]
    out += ["| method | produced | refused | refused at |", "|---|---|---|---|"]
    for method in ("dpp", "dpp-real", "balanced"):
        mine = [r for r in records if r["method"] == method]
        bad = [r for r in mine if r.get("failure")]
        where = ", ".join(sorted({f"{r['model']}" for r in bad})) or "-"
        out.append(f"| {method} | {len(mine) - len(bad)} | {len(bad)} | {where} |")
    return out


def _goal_accuracy_one(
    records: list[dict[str, Any]],
    norms: dict[str, float] | None,
    method: str,
    title: str,
) -> list[str]:
    norms = norms or {}
    rows = dpp_vs_balanced(records, method)
    out = ["", f"## Goal: {title}: error within 2x of balanced truncation's", ""]
    if not rows:
        return [*out, f"No pair of {method} and balanced truncation results."]
    ratios = np.array([r["ratio"] for r in rows])
    geo = float(np.exp(np.mean(np.log(ratios))))
    out += [
        f"Over {len(rows)} (model, order) pairs, {method}'s error / balanced truncation's: "
        "geometric "
        f"mean {geo:.3g}, median {float(np.median(ratios)):.3g}, arithmetic mean "
        f"{float(np.mean(ratios)):.3g}, range {ratios.min():.3g} to {ratios.max():.3g}. "
        f"Goal (geometric mean <= 2): **{'reached' if geo <= 2.0 else 'not reached'}**. "
        f"DPP is better (ratio < 1) in {int(np.sum(ratios < 1.0))} pairs, within 2x in "
        f"{int(np.sum(ratios <= 2.0))}, worse than 2x in {int(np.sum(ratios > 2.0))}.",
        "",
        f"| model | order | {method} | balanced | {method} / balanced |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['model']} | {r['order']} | {_fmt(r['dpp'])} | {_fmt(r['balanced'])} | "
            f"{r['ratio']:.3g} |"
        )
    worse_than_zero = [r for r in rows if r["dpp"] > norms.get(r["model"], np.inf)]
    if worse_than_zero:
        rest = np.array([r["ratio"] for r in rows if r not in worse_than_zero])
        out += [
            "",
            f"{method}'s error exceeds the norm of the stable part itself (worse than dropping the "
            "stable part altogether) at: "
            + ", ".join(f"{r['model']} r={r['order']}" for r in worse_than_zero)
            + ". Without these pairs the geometric mean of the ratio is "
            + (f"{float(np.exp(np.mean(np.log(rest)))):.3g}." if rest.size else "undefined."),
        ]
    models = list(dict.fromkeys(r["model"] for r in rows))
    out += ["", "Per model (geometric mean of the ratio):", ""]
    for m in models:
        mr = np.array([r["ratio"] for r in rows if r["model"] == m])
        out.append(f"- {m}: {float(np.exp(np.mean(np.log(mr)))):.3g}")
    return out


def _goal_time(scaling: list[dict[str, Any]]) -> list[str]:
    out = ["", "## Scaling and the time goal", ""]
    if not scaling:
        return [*out, "Scaling not run."]
    summary = scaling_summary(scaling)
    out.append(
        f"Wall time of one reduction to order 10 [s]; `{BASELINE}` is plain SLICOT balanced "
        "truncation through slycot, timed in the same run as the baseline. Sizes below 500: best "
        f"of three. Exponent: least-squares slope of log t against log n for n >= {FIT_FROM}."
    )
    for family in summary["exponents"]:
        ns = sorted({r["n"] for r in scaling if r["family"] == family})
        methods = list(dict.fromkeys(r["method"] for r in scaling if r["family"] == family))
        out += ["", f"### {family}", ""]
        out.append("| method | " + " | ".join(f"n = {n}" for n in ns) + " | exponent |")
        out.append("|---|" + "---|" * (len(ns) + 1))
        for method in methods:
            cells = []
            for n in ns:
                hit = [
                    r
                    for r in scaling
                    if r["family"] == family and r["method"] == method and r["n"] == n
                ]
                rec = hit[0] if hit else None
                if rec is None:
                    cells.append("")
                elif rec["seconds"] is None:
                    cells.append("-")
                else:
                    cells.append(f"{rec['seconds']:.3g}")
            p = summary["exponents"][family].get(method)
            cells.append("-" if p is None else f"{p:.2f}")
            out.append(f"| {method} | " + " | ".join(cells) + " |")
    skipped = sorted({r["skipped"] for r in scaling if r["seconds"] is None and r["skipped"]})
    if skipped:
        out += ["", "Not run (`-`): " + "; ".join(skipped) + "."]
        out.append(
            "The exponent of a method is fitted over the sizes it ran at (from n = "
            f"{FIT_FROM} up to its largest)."
        )
    out += ["", "![scaling](scaling.png)", ""]
    out.append(f"Goal: DPP's time at n = {GOAL_N} within 3x of slycot's balanced truncation:")
    out.append("")
    for family, r in summary["dpp_over_baseline"].items():
        if r["ratio"] is None:
            largest = r.get("largest_n_run")
            out.append(
                f"- {family} (n = {r['n']}): DPP produced no result at this size (it refuses "
                "where its step 2 breaks down; see above), the largest size it ran at is "
                f"{largest if largest is not None else 'none'}: **not reached**."
            )
            continue
        verdict = "reached" if r["ratio"] <= 3.0 else "not reached"
        out.append(
            f"- {family} (n = {r['n']}): DPP {r['dpp']:.3g} s, {BASELINE} {r['baseline']:.3g} s, "
            f"ratio {r['ratio']:.3g}: **{verdict}**."
        )
    return out


def model_info(name: str, model: Any, info: dict[str, Any]) -> dict[str, Any]:
    """The per-model line of the report."""
    sys = model.system
    return {
        "n": model.n,
        "inputs": int(sys.ninputs),
        "outputs": int(sys.noutputs),
        "n_unstable": info["n_unstable"],
        "hinf_stable": info["hinf_stable"],
        "orders": info["orders"],
        "source": model.source,
        "dpp_realisation_error": info.get("dpp_realisation_error"),
        "reference_order": info["reference_order"],
        "reference_margin": info["reference_margin"],
        "direct_check": info["direct_check"],
        "n_stable": model.n - info["n_unstable"],
    }


def figure_names(models: Sequence[str]) -> dict[str, str]:
    """The PNG file name of each model's error plot."""
    return {m: f"error_{m}.png" for m in models}
