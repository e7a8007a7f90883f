"""``report.md`` from the results of :func:`sbtwb_sim.paper.build.build_results`.

Every number in the report is read from the results dict (computed by the command); the only
literals are the paper's own statements, quoted as such.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..analysis.response import SETTLING_BAND
from ..analysis.verdict import BAND_REL, HIDDEN_TOL
from ..formatting import fmt, fmt_complex, fmt_percent
from ..poles import CLUSTER_BAND_FACTOR, MARGINAL, UNSTABLE, classify
from ..settings import SUPPLY_V
from .claims import IDENTICAL_TOL
from .table2 import NUMERICAL_ZERO, TOLERANCE

__all__ = ["render_report"]


def _of_kind(values: list[Any], kind: str) -> list[complex]:
    """The poles the project's one classifier (:func:`sbtwb_sim.poles.classify`) labels ``kind``."""
    ev = np.asarray([complex(p) for p in values], dtype=complex)
    labels, _ = classify(ev)
    return [complex(p) for p, k in zip(ev, labels, strict=True) if k == kind]


def _not_stable(values: list[Any]) -> list[complex]:
    return _of_kind(values, UNSTABLE) + _of_kind(values, MARGINAL)


def _poles(values: list[Any], limit: int = 6) -> str:
    items = [fmt_complex(p) for p in values]
    return ", ".join(items[:limit]) + (f", ... ({len(items)} in all)" if len(items) > limit else "")


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _controller_rows(results: dict[str, Any]) -> list[list[str]]:
    rows = []
    for ev in results["controllers"].values():
        if not ev["available"]:
            rows.append(
                [
                    ev["label"],
                    str(ev["order"]),
                    "**not producible**",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                ]
            )
            continue
        v, m, r = ev["verdict"], ev["margins"], ev["response"]
        hidden = ", ".join(fmt_complex(h["pole"], 2) for h in v["hidden_modes"]) or "none"
        rows.append(
            [
                ev["label"],
                str(ev["order"]),
                f"**{v['label']}**",
                fmt(v["max_real_part"]),
                hidden,
                fmt(m["gain_lower"]),
                fmt(m["gain_upper"]),
                fmt(m["phase_margin_deg"]),
                fmt(m["delay_margin_s"]),
                fmt(r["peak_abs_tilt_rad"]),
                fmt(r["overshoot"]),
                str(r["oscillations"]),
                fmt(r["settling_time_s"]),
                fmt(r["peak_abs_voltage_v"]),
            ]
        )
    return rows


def _claims(results: dict[str, Any]) -> list[str]:
    lines = ["## The paper's claims", ""]
    names: list[str] = []
    for c in results["claims"]:
        for v in c["variants"]:
            if v["variant"] not in names:
                names.append(v["variant"])
    rows = []
    for c in results["claims"]:
        by = {v["variant"]: v for v in c["variants"]}
        rows.append(
            [c["id"], c["text"], c["figure"]] + [by[n]["status"] if n in by else "-" for n in names]
        )
    lines += _table(["id", "claim", "figure", *names], rows)
    counts = []
    for n in names:
        vs = [v for c in results["claims"] for v in c["variants"] if v["variant"] == n]
        rep = sum(1 for v in vs if v["status"] == "reproduced")
        cannot = sum(1 for v in vs if v["status"] == "cannot be evaluated")
        counts.append(
            f"{n}: {rep} of {len(vs)} reproduced"
            + (f", {cannot} cannot be evaluated" if cannot else "")
        )
    lines += ["", "Tally: " + "; ".join(counts) + "."]
    lines += ["", "The numbers behind each outcome:", ""]
    for c in results["claims"]:
        for v in c["variants"]:
            lines.append(f"- **{c['id']} ({v['variant']}): {v['status']}.** {v['detail']}")
    lines += [
        "",
        'Criteria, fixed before comparing: "almost identical" means '
        f"max |theta_a(t) - theta_b(t)| <= {IDENTICAL_TOL:g} theta0 over the window; stable / "
        "unstable is the closed-loop verdict below; oscillations and overshoot as defined at the "
        'end. The "printed" variant uses the controller files (the paper\'s coefficients '
        'verbatim), the "computed" one this project\'s reductions of eq. (7) (DPP with Step '
        '2.1 on the stable part\'s controller-Hessenberg form, the default), "computed-given" '
        'the same with DPP\'s `coordinates="given"`: `zgees` on the stable part as Step 1 '
        "returns it for the cascade `controllers.load` builds (the balanced, Schur and Hankel "
        "reductions do not depend on the coordinates); eq. (7) itself is the printed one in all.",
        "",
    ]
    return lines


def _kept_line(results: dict[str, Any], name: str, entry: dict[str, Any]) -> str:
    """What a printed DPP controller keeps of eq. (7)'s ranking, and what that explains."""
    kept = entry["stable_poles"]
    desc = ", ".join(
        f"{fmt_complex(k['printed_pole'])} (nearest ranked pole "
        f"{fmt_complex(k['nearest_ranked_pole'])}, rank {k['rank']})"
        for k in kept
    )
    line = f"  - `{name}` (order {entry['order']}) keeps the stable pole(s) {desc}."
    ret = entry.get("retruncated")
    if ret and ret.get("max_rel_dev") is not None:
        line += (
            " Keeping exactly those poles with this project's steps 2 and 4 (a diagnostic, "
            "`truncate_keeping`, not a fit) gives coefficients within "
            f"{fmt(ret['max_rel_dev'] * 100, 3)} % of the printed ones "
            f"({'all' if ret['all_within'] else 'not all'} within {TOLERANCE:.0%})."
        )
        ranks = [k["rank"] for k in kept]
        first = sorted(ranks) == list(range(1, len(ranks) + 1))
        comp = next(
            (
                c
                for c in results["table2"]
                if c["printed"] == name and c["computed"] == f"dpp:{entry['order']}"
            ),
            None,
        )
        if first and comp and comp["available"]:
            line += (
                " Step 3 ranks exactly these poles first, and the computed "
                f"`dpp:{entry['order']}` is within {fmt_percent(comp['max_rel_dev'])} of the "
                "printed coefficients."
            )
        else:
            line += (
                " Step 3 ranks other poles first, so the computed controller's "
                "difference comes from which poles step 3 ranks first, not from the "
                "triangular realisation or the truncation."
            )
    elif entry.get("retruncation_error"):
        line += f" Re-truncating with them failed: {entry['retruncation_error']}"
    return line


def _ranking_differences(results: dict[str, Any]) -> list[str]:
    """The DPP ranking of eq. (7) and what each printed DPP controller keeps of it."""
    rank = results.get("dpp_ranking", {})
    if "ranking" not in rank:
        return []
    top = rank["ranking"][:3]
    lines = [
        "- **DPP ranking (step 3).** This project ranks the stable poles of eq. (7) by the "
        f"{rank['index_name']}; the first three are "
        + "; ".join(f"{fmt_complex(r['pole'])} (index {fmt(r['index'])})" for r in top)
        + ". The unstable part kept exactly is "
        + _poles(rank["unstable_part"])
        + "."
    ]
    for name, entry in rank["paper_kept"].items():
        lines.append(_kept_line(results, name, entry))
    lines.append("")
    return lines


def _differences(results: dict[str, Any]) -> list[str]:
    """The section on where and why the results differ from the paper."""
    lines = ["## Where the results differ from the paper, and why", ""]
    for c in results["claims"]:
        for v in c["variants"]:
            if v["status"] != "reproduced":
                lines.append(f"- {c['id']} ({v['variant']}) {v['status']}: {v['detail']}")
    lines.append("")
    lines += _ranking_differences(results)
    ctrl = results["controllers"]
    bt = ctrl.get("printed:paper_bt4")
    full = ctrl.get("printed:paper_r15")
    if bt and full and bt["available"]:
        lines.append(_rb_line(results, bt, full))
    lines += _rc_lines(results)
    lines.append(
        "- **Overshoot.** For a regulator released from theta0 the response starts at its "
        "largest value, so the overshoot here is the excursion past 0 to the other side (see "
        "the definitions); the peak |theta| is listed too. The paper does not define its "
        "measure."
    )
    lines.append(
        "- **Voltage.** Eq. (7)'s feed-through D = "
        + fmt(ctrl["printed:paper_r15"]["controller"]["D"])
        + " V/rad puts "
        + fmt(ctrl["printed:paper_r15"]["response"]["peak_abs_voltage_v"])
        + " V on the motor at t = 0 for the initial tilt; the paper's simulations have no limit "
        f"on U, and neither has this linear analysis (the paper's motor is a {SUPPLY_V:g} V one)."
    )
    lines.append("")
    return lines


def _rb_line(results: dict[str, Any], bt: dict[str, Any], full: dict[str, Any]) -> str:
    """What the printed R_rb keeps of eq. (7), every statement decided by the numbers."""
    den = bt["controller"]["den"]
    scale = max(abs(x) for x in den) or 1.0
    tail_zero = [abs(x) <= NUMERICAL_ZERO * scale for x in den[-2:]]
    n_axis = len(_of_kind(bt["controller"]["poles"], MARGINAL))
    n_axis_full = len(_of_kind(full["controller"]["poles"], MARGINAL))
    keeps = all(tail_zero) and n_axis >= n_axis_full
    lead, gain = float(bt["controller"]["num"][0]), float(full["controller"]["D"])
    same_sign = (lead > 0) == (gain > 0)
    comp = next(
        (c for c in results["table2"] if c["printed"] == "paper_bt4" and c["available"]), None
    )
    line = (
        "- **R_rb (balancmr).** Its printed poles are "
        + _poles(bt["controller"]["poles"])
        + "; eq. (7)'s unstable and near-origin poles are "
        + _poles(_not_stable(full["controller"]["poles"]))
        + f". The printed R_rb {'keeps' if keeps else 'does not keep'} the double integrator "
        f"({n_axis} of its poles are on the axis, against {n_axis_full} of eq. (7); its "
        f"denominator ends in {fmt(den[-2])} s + {fmt(den[-1])}), and its numerator's leading "
        f"coefficient is printed as {fmt(lead)} "
        f"({'the same sign as' if same_sign else 'the opposite sign to'} eq. (7)'s "
        f"high-frequency gain {fmt(gain)}; kept verbatim)."
    )
    if comp is not None:
        line += (
            " Against this project's balanced 4th order (unstable part kept exactly, stable "
            f"part reduced) its coefficients deviate by up to {fmt_percent(comp['max_rel_dev'])} "
            f"({'all' if comp['all_within'] else 'not all'} within {TOLERANCE:.0%})."
        )
    return line


def _coeff_diff(a: dict[str, Any], b: dict[str, Any]) -> float | None:
    """Largest relative difference of the TF coefficients of two available controllers."""
    out = 0.0
    for poly in ("num", "den"):
        x, y = a["controller"][poly], b["controller"][poly]
        if len(x) != len(y):
            return None
        scale = max(abs(v) for v in x) or 1.0
        for u, v in zip(x, y, strict=True):
            if abs(u) > 1e-6 * scale:
                out = max(out, abs(u - v) / abs(u))
    return out


def _rc_lines(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    comp = next((c for c in results["table2"] if c["printed"] == "paper_schur4"), None)
    ctrl = results["controllers"]
    if comp and comp["available"]:
        den_ok = (comp["max_rel_dev_den"] or 0.0) <= TOLERANCE
        num_ok = (comp["max_rel_dev_num"] or 0.0) <= TOLERANCE
        v_printed = ctrl["printed:paper_schur4"]["verdict"]["label"]
        v_computed = ctrl["schur:4"]["verdict"]["label"]
        lines.append(
            "- **R_rc (Schur).** Against this project's Schur 4th order, the printed R_rc's "
            f"denominator agrees within {fmt_percent(comp['max_rel_dev_den'])} and its numerator "
            f"within {fmt_percent(comp['max_rel_dev_num'])}: the poles "
            f"{'agree' if den_ok else 'differ'}, the numerator coefficients "
            f"{'agree' if num_ok else 'differ'} (5 % tolerance). Verdicts: printed "
            f"{v_printed}, computed {v_computed}."
        )
    ctrl = results["controllers"]
    a, b = ctrl.get("schur:4"), ctrl.get("balanced:4")
    if a and b and a["available"] and b["available"]:
        diff = _coeff_diff(b, a)
        if diff is not None:
            lines.append(
                "- This project's Schur and balanced 4th orders differ by at most "
                f"{fmt_percent(diff)} in their coefficients (Safonov-Chiang's Schur method and "
                "balanced "
                "truncation give the same transfer function in exact arithmetic)."
            )
    return lines


def _table2(results: dict[str, Any]) -> list[str]:
    lines = [
        "## Table II side by side",
        "",
        f"Relative deviation = |computed - printed| / |printed|; a printed coefficient of "
        f"magnitude <= {NUMERICAL_ZERO:g} x the largest of its polynomial is a numerical "
        "zero (printed round-off) and is not judged. Denominators are monic. Poles are "
        "matched by least total distance; their deviation is |dp| / max(|p|, 1 rad/s).",
        "",
    ]
    for comp in results["table2"]:
        lines.append(f"### `{comp['printed']}` against `{comp['computed']}`")
        lines.append("")
        if not comp["available"]:
            lines.append(f"**Not producible:** {comp['reason']}")
            lines.append("")
        rows = []
        for r in comp["rows"]:
            if r["numerical_zero"]:
                dev = "numerical zero"
            elif r["rel_dev"] is None:
                dev = "-"
            else:
                dev = f"{r['rel_dev'] * 100:.3g} %" + ("" if r["within_tolerance"] else " **>5 %**")
            rows.append([r["poly"], f"s^{r['power']}", fmt(r["printed"]), fmt(r["computed"]), dev])
        lines += _table(["", "power", "printed", "computed", "deviation"], rows)
        lines.append("")
        prow = [
            [
                fmt_complex(p["printed"]),
                fmt_complex(p["computed"]),
                "-" if p["rel_dev"] is None else fmt(p["rel_dev"], 3),
            ]
            for p in comp["poles"]
        ]
        lines += _table(["printed pole", "computed pole", "deviation"], prow)
        lines.append("")
        if comp["available"]:
            lines.append(
                "Largest judged deviation in the numerator: "
                f"{fmt_percent(comp.get('max_rel_dev_num'))}, in the denominator: "
                f"{fmt_percent(comp.get('max_rel_dev_den'))}."
            )
            lines.append(
                f"Largest judged coefficient deviation: {fmt(comp['max_rel_dev'] * 100, 3)} % "
                f"({'all' if comp['all_within'] else 'not all'} within {TOLERANCE:.0%})."
            )
            lines.append("")
    return lines


def _ranking(results: dict[str, Any]) -> list[str]:
    rank = results.get("dpp_ranking", {})
    if "ranking" not in rank:
        return []
    lines = ["## DPP: the dominance ranking of eq. (7)'s stable poles", ""]
    rows = [[str(r["rank"]), fmt_complex(r["pole"]), fmt(r["index"])] for r in rank["ranking"]]
    lines += _table(["rank", "pole (a pair once)", rank["index_name"]], rows)
    lines.append("")
    return lines


def _kept(poles: list[Any]) -> str:
    return (
        ", ".join(
            fmt_complex(complex(p)) + ("" if complex(p).imag == 0 else " (pair)") for p in poles
        )
        or "none"
    )


def _start_order_paragraphs(results: dict[str, Any]) -> list[str]:
    """Where Step 2.1's Schur form is computed, and its starting order (both coordinates)."""
    ctrl = results["controllers"]
    ranking = results.get("dpp_ranking", {})
    rank = ranking.get("ranking", [])
    default = ", ".join(fmt_complex(r["pole"]) for r in rank[:3])
    start_default = _poles(ranking.get("start_poles", []), 5)
    lines = [
        "DPP as printed takes each pole's index at its *current* position in the triangular "
        "realisation, and that index depends on the poles before it (at the front it is "
        "2 |G_s(-conj(lambda))|). The paper does not say in which coordinates Step 2.1's Schur "
        "form is computed. This project computes it, with `zgees`, on the stable part's "
        "controller-Hessenberg form (the orthogonal basis whose first vector is b / ||b|| and in "
        "which A_s is upper Hessenberg: the orthogonal counterpart of the companion realisation "
        "MATLAB's ss(tf(...)) gives; unique up to signs under any orthogonal change of the input's "
        "coordinates, not under a general similarity). The starting order is whatever `zgees` "
        "returns for that Hessenberg matrix; nothing is sorted or tuned. For eq. (7) it is "
        f"{start_default}, and Step 3 ranks {default} first.",
        "",
    ]
    given = ranking.get("given_coordinates")
    if given:
        g_rank = ", ".join(fmt_complex(r["pole"]) for r in given["ranking"][:3])
        parts = []
        for r in (3, 4, 5):
            ev = ctrl.get(f"dpp-given:{r}", {})
            if ev.get("available"):
                parts.append(f"order {r} {ev['verdict']['label']}")
            elif ev:
                parts.append(f"order {r} not producible ({ev.get('error')})")
        lines.append(
            '**In the caller\'s coordinates** (`coordinates="given"`, a diagnostic: `zgees` on '
            "the stable part as Step 1, an ordered real Schur form of the input's A, hands it over "
            "for the block lower-triangular cascade `controllers.load` builds), `zgees` returns "
            f"{_poles(given['start_poles'], 5)}, Step 3 ranks {g_rank} first, and the reduced "
            "controllers are: " + "; ".join(parts) + ". Their Table II comparison is under "
            '"Table II side by side" (`dpp-given:*`).'
        )
        lines.append("")
    return lines


def _random_orders(st: dict[str, Any]) -> list[str]:
    """Step 3 over the seeded random starting orders: first picks, orders 4 and 5."""
    m = st["m"]
    lines = [
        f"**Random starting orders.** Over M = {m} seeded random starting orders (random "
        "permutations of the complex triangular realisation's diagonal, applied by `ztrexc` "
        f"moves before Step 3; `numpy.random.default_rng({st['seed']})`), the pole ranked first "
        "is:",
        "",
    ]
    lines += _table(
        ["pole ranked first", "fraction"],
        [[k, fmt_percent(v)] for k, v in st["first_pick_frequency"].items()],
    )
    lines.append("")
    for r in (4, 5):
        lines.append(
            "- Order "
            f"{r}: stabilising (linear verdict) {fmt_percent(st[f'order{r}_stable_fraction'])}"
            f", balancing the MuJoCo bicycle from 1 deg with the unlimited supply "
            f"{fmt_percent(st[f'order{r}_mujoco_balance_fraction'])}, not producible (the order "
            "would split a pair) "
            f"{fmt_percent(st[f'order{r}_not_producible_fraction'])}. Kept stable poles: "
            + "; ".join(
                f"{_kept(k['kept_stable_poles'])} {fmt_percent(k['fraction'])} ({k['verdict']}"
                + (f", MuJoCo {k['mujoco']}" if k["mujoco"] else "")
                + ")"
                for k in st[f"order{r}_kept_sets"]
            )
            + "."
        )
    lines.append(
        f"- {st['distinct_controllers']} distinct reduced controllers (a DPP truncation is "
        "determined by its set of kept poles), each run once in MuJoCo "
        f"({st['mujoco_runs']} runs)."
    )
    lines.append("")
    return lines


def _front_paragraph(fr: dict[str, Any]) -> list[str]:
    """The position-independent variant (``dpp-front``)."""
    if not fr:
        return []
    first = fr["ranking"][0]["pole"] if fr.get("ranking") else None
    parts = []
    for r in (4, 5):
        o = fr.get(f"order{r}", {})
        if o.get("available"):
            parts.append(
                f"order {r} keeps {_kept(o['kept_stable_poles'])}: {o['verdict']}"
                + (f", MuJoCo {o['mujoco']}" if o.get("mujoco") else "")
            )
        else:
            parts.append(f"order {r} not producible ({o.get('error')})")
    return [
        '**Position-independent variant** (`method="dpp-front"`: each remaining '
        "candidate's index as if it had been moved to the front; it does not depend on the "
        f"starting order). It ranks {fmt_complex(first)} first; " + "; ".join(parts) + ".",
        "",
    ]


def _orthogonal_paragraph(co: dict[str, Any]) -> list[str]:
    """DPP in random orthogonal coordinates of eq. (7), loaded and given."""
    if not co:
        return []
    k = len(co["seeds"])
    lines = [
        f"**Random orthogonal coordinates.** For {k} random orthogonal changes of eq. (7)'s "
        "state coordinates (`scipy.stats.ortho_group`, seeds "
        f'{co["seeds"][0]}-{co["seeds"][-1]}), `reduce(..., method="dpp")` ranks first: '
        + ", ".join(f"{p} {fmt_percent(v)}" for p, v in co["first_pick_frequency"].items())
        + f"; unstable parts kept: {sorted(set(co['n_unstable']))} poles. The same transfer "
        "function as in the loaded coordinates means max |G_q - G| / |G| < "
        f"{fmt(co['unchanged_tol'])} on 200 frequencies from 0.01 to 1000 rad/s."
    ]
    lines += _coordinate_lines(co, "reduction in the loaded coordinates")
    gc = co.get("given_coordinates")
    if gc:
        lines.append("")
        lines.append(
            'With `coordinates="given"` (`zgees` on Step 1\'s real Schur form in each of '
            "those coordinates) the first pick is "
            + ", ".join(f"{p} {fmt_percent(v)}" for p, v in gc["first_pick_frequency"].items())
            + "; against the given-coordinates reduction of eq. (7) as loaded (the cascade):"
        )
        lines += _coordinate_lines(gc, "given-coordinates reduction of the cascade")
    lines.append("")
    return lines


def _step3(results: dict[str, Any]) -> list[str]:
    """The section on Step 3's dependence on the starting order and on the coordinates."""
    st = results.get("step3_start_order")
    if not st:
        return []
    fr = results.get("front_variant", {})
    co = results.get("coordinate_invariance", {})
    lines = ["## Step 3: the starting order and the coordinates decide which poles DPP keeps", ""]
    lines += _start_order_paragraphs(results)
    lines += _random_orders(st)
    lines += _front_paragraph(fr)
    lines += _orthogonal_paragraph(co)
    lines += _c9_meaning(results, st, fr, co, results["controllers"])
    return lines


def _coordinate_lines(co: dict[str, Any], against: str) -> list[str]:
    """One line per order of a coordinate study (``sensitivity.coordinate_invariance``)."""
    lines = []
    for r in (4, 5):
        diff = co.get(f"order{r}_median_rel_tf_difference")
        same = co.get(f"order{r}_unchanged_fraction")
        lines.append(
            f"- Order {r}: stabilising {fmt_percent(co[f'order{r}_stable_fraction'])}, MuJoCo "
            f"balance {fmt_percent(co[f'order{r}_mujoco_balance_fraction'])}, every Table II "
            f"coefficient within {TOLERANCE:.0%} in "
            f"{fmt_percent(co[f'order{r}_table2_within_fraction'])} (largest deviation "
            f"{fmt_percent(co[f'order{r}_table2_max_rel_dev'])})"
            + (
                f"; the same transfer function as the {against} in {fmt_percent(same)} (median max "
                f"|G_q - G| / |G| {fmt(diff, 3)}, largest "
                f"{fmt(co.get(f'order{r}_max_rel_tf_difference'), 3)})"
                if diff is not None
                else f"; there is no {against} of this order to compare with"
            )
            + "."
        )
    return lines


def _c9_meaning(
    results: dict[str, Any],
    st: dict[str, Any],
    fr: dict[str, Any],
    co: dict[str, Any],
    ctrl: dict[str, Any],
) -> list[str]:
    """What the numbers say about the paper's claim that DPP's 4th order beats BT's."""
    bt = ctrl.get("balanced:4", {})
    bt_label = (
        bt.get("verdict", {}).get("label", "not producible")
        if bt.get("available")
        else ("not producible")
    )
    bt_p = ctrl.get("printed:paper_bt4", {}).get("verdict", {}).get("label", "-")
    d4 = ctrl.get("dpp:4", {})
    d4_label = d4["verdict"]["label"] if d4.get("available") else "not producible"
    f4 = st.get("order4_stable_fraction") or 0.0
    f4m = st.get("order4_mujoco_balance_fraction")
    c4 = co.get("order4_stable_fraction") if co else None
    front4 = fr.get("order4", {}).get("verdict") if fr else None
    if f4 >= 0.9:
        verdict_text = "DPP's 4th order stabilises the bicycle for almost every starting order"
    elif f4 >= 0.5:
        verdict_text = "DPP's 4th order stabilises the bicycle for most, not all, starting orders"
    else:
        verdict_text = (
            "DPP's 4th order stabilises the bicycle only for a minority of starting orders"
        )
    g4 = ctrl.get("dpp-given:4", {})
    g4_label = g4["verdict"]["label"] if g4.get("available") else "not producible"
    line = (
        "**What this means for the paper's conclusion (C9: DPP's 4th order balances the bicycle, "
        f"balanced truncation's does not).** {verdict_text}: {fmt_percent(f4)} of {st['m']} "
        f"random starting orders (MuJoCo: {fmt_percent(f4m)}). With the starting order `zgees` "
        "returns for "
        f"the controller-Hessenberg form (the default) it is {d4_label}; in the caller's "
        f'cascade coordinates (`coordinates="given"`) {g4_label}'
    )
    if c4 is not None:
        line += f"; in random orthogonal coordinates stabilising in {fmt_percent(c4)}"
    if front4:
        line += f"; the position-independent variant's 4th order is {front4}"
    line += (
        f". Balanced truncation's 4th order, which does not depend on any ordering or "
        f"coordinates, is {bt_label} (computed; the printed R_rb: {bt_p}). "
    )
    if bt_label == "stable":
        line += (
            "With eq. (7)'s unstable part kept exactly, balanced truncation's 4th order "
            "stabilises the loop too, so on this criterion DPP's 4th order is at best as good "
            "as balanced truncation's, never better; the printed R_rb fails because it is not "
            "the balanced truncation of eq. (7)'s stable part plus its unstable part (see "
            '"Where the results differ"). '
        )
    if f4 < 0.5:
        line += (
            "So whether DPP's 4th order balances the bicycle is decided by the starting order, "
            "not by the dominance index alone: the coordinate-independent default "
            f"(controller-Hessenberg) order gives a loop that is {d4_label}, the cascade's "
            f"given order one that is {g4_label}, and most random starting orders none that is "
            "stable."
        )
    else:
        line += "So the claim holds for most starting orders; the fractions above are its margin."
    return [line, ""]


def _hidden(results: dict[str, Any]) -> list[str]:
    ctrl = results["controllers"]
    full = ctrl["printed:paper_r15"]["verdict"]
    lines = ["## Hidden modes and the near-origin poles", ""]
    lines.append(
        "The plant's zero at s = 0 (computed: " + _poles(results["plant"]["zeros"]) + ") meets "
        "the controller's pole(s) at s = 0. Every closed-loop eigenvalue in the axis band "
        f"(a simple one with |Re| <= {BAND_REL:g} max(1, max |lambda|), one of a cluster with "
        f"|Re| <= {CLUSTER_BAND_FACTOR:g} sqrt(eps) max(1, max |lambda|): the one pole classifier, "
        "`sbtwb_sim.poles.classify`) is tested with its spectral projector: its "
        "amplitude in theta per radian of initial tilt and per unit impulse of w. Below "
        f"{HIDDEN_TOL:g} it is a hidden "
        "mode, reported and not judged; the verdict rests on the other eigenvalues."
    )
    lines.append("")
    for key in ("printed:paper_r15", "printed:paper_dpp4", "printed:paper_dpp5"):
        ev = ctrl[key]
        v = ev["verdict"]
        for h in v["hidden_modes"]:
            lines.append(
                f"- {ev['label']}: hidden mode at {fmt_complex(h['pole'], 3)}: {h['reason']}."
            )
        if v["controller_axis_poles"]:
            lines.append(
                f"  Controller poles within the band: {_poles(v['controller_axis_poles'])}."
            )
    lines.append("")
    counts = []
    for key in ("printed:paper_dpp5", "printed:paper_dpp4", "printed:paper_dpp3"):
        ev = ctrl[key]
        ny = ev["margins"]["nyquist"]
        counts.append(
            f"{ev['label']}: controller poles in the band "
            f"{_poles(ev['verdict']['controller_axis_poles'])}; "
            f"roots near the origin: {ny['open_loop_origin_roots']} open-loop, "
            f"{ny['closed_loop_origin_roots']} closed-loop (the hidden mode); largest real part "
            f"of the judged closed-loop poles: {fmt(ev['verdict']['max_real_part'])}"
        )
    offsets = [
        abs(complex(p).imag)
        for key in ("printed:paper_dpp5", "printed:paper_dpp4", "printed:paper_dpp3")
        for p in ctrl[key]["verdict"]["controller_axis_poles"]
    ]
    lines.append(
        "The printed Table II controllers put their near-origin pair off the origin by up to "
        f"+-{fmt(max(offsets, default=0.0), 3)} j (their rounded coefficients stand for a double "
        "pole at 0). Both poles are "
        "inside the band and their sign is never judged. In the closed loop one of the pair "
        "meets the plant's zero and becomes the hidden mode above; the other is moved off the "
        "axis by the feedback (the loop's integral action):"
    )
    lines += [f"- {c}." for c in counts]
    lines.append("")
    lines.append(f"Band used for eq. (7): {fmt(full['band'])} 1/s.")
    lines.append("")
    return lines


def _margins(results: dict[str, Any]) -> list[str]:
    full = results["controllers"]["printed:paper_r15"]
    plant_rhp = _of_kind(results["plant"]["poles"], UNSTABLE)
    ctrl_rhp = _of_kind(full["controller"]["poles"], UNSTABLE)
    ctrl_axis = _of_kind(full["controller"]["poles"], MARGINAL)
    lines = ["## Margins", ""]
    lines.append(
        "L = R P, the loop cut at the plant input. With eq. (7), L has "
        f"{len(plant_rhp) + len(ctrl_rhp)} open-loop poles in the right half-plane (the "
        f"plant's {_poles(plant_rhp)} and the controller's {_poles(ctrl_rhp)}) and "
        f"{len(ctrl_axis)} controller poles at the origin ({_poles(ctrl_axis)}, one of them "
        "cancelled by the plant's zero), so the loop is stable only for gain factors k in an "
        "interval (k_lower, k_upper) around 1: k_lower < 1 is the lower gain margin (the gain "
        "may drop that far), k_upper > 1 the upper one; '-' means no bound. Both are checked "
        "on the closed-loop eigenvalues just inside and outside. The phase margin is the smallest "
        "phase rotation at a gain crossover |L| = 1 that puts L on -1 (negative: a phase "
        "lead of that size destabilises, positive: a lag); the delay margin is the smallest "
        "pure delay that does, min over the crossovers of (PM mod 360 deg) / w. They come from "
        "a dense, adaptively refined frequency grid, and the Nyquist count on the same grid "
        "is checked against the closed-loop eigenvalues (`consistent`). Margins are not "
        "defined for unstable loops."
    )
    lines.append("")
    rows = []
    for ev in results["controllers"].values():
        if not ev["available"]:
            continue
        m = ev["margins"]
        crossings = "; ".join(
            f"{fmt(c['phase_margin_deg'], 3)} deg at {fmt(c['omega'], 3)}"
            for c in m["gain_crossovers"]
        )
        rows.append(
            [
                ev["label"],
                fmt(m["gain_lower"]),
                fmt(m["gain_lower_db"], 3),
                fmt(m["gain_upper"]),
                fmt(m["gain_upper_db"], 3),
                fmt(m["phase_margin_deg"]),
                fmt(m["delay_margin_s"]),
                crossings or "-",
                fmt(m["nyquist"]["winding_ccw"], 3),
                "yes" if m["nyquist"]["consistent"] else "**no**",
            ]
        )
    lines += _table(
        [
            "controller",
            "k_lower",
            "dB",
            "k_upper",
            "dB",
            "PM [deg]",
            "delay [s]",
            "gain crossovers (PM at w [rad/s])",
            "Nyquist winding",
            "consistent",
        ],
        rows,
    )
    lines.append("")
    return lines


def render_report(results: dict[str, Any]) -> str:
    """The Markdown report."""
    lines = [
        "# The paper's results, regenerated",
        "",
        "N. K. Trung et al., *Research on the Application of the Model Order Reduction Algorithm "
        "in Designing a Robust Controller for the Balance System of a Self-Balancing Two-Wheeled "
        "Bicycle*, ETASR 15(1), 2025. Generated by `sbtwb paper` "
        f"(sbtwb-sim {results['versions']['sbtwb_sim']}, python-control "
        f"{results['versions']['control']}) at {results['generated_utc']} in "
        f"{fmt(results.get('total_time_s', results['analysis_time_s']), 3)} s. Every number below "
        "is computed by the command.",
        "",
        f"Test: theta0 = {fmt(results['theta0_rad'])} rad (pi/180), controller at rest, w = 0, "
        "negative feedback u = R(s)(w - theta), the linear plant of eq. (5) with Table I; exact "
        "LTI solution (matrix exponential, 1 ms step, 5 s).",
        "",
    ]
    lines += _claims(results)
    lines += _differences(results)
    lines += ["## Every controller", ""]
    lines += _table(
        [
            "controller",
            "order",
            "verdict",
            "max Re (judged) [1/s]",
            "hidden modes",
            "k_lower",
            "k_upper",
            "PM [deg]",
            "delay margin [s]",
            "peak abs theta [rad]",
            "overshoot",
            "oscillations",
            "settling 2 % [s]",
            "peak abs U [V]",
        ],
        _controller_rows(results),
    )
    lines.append("")
    missing = [ev for ev in results["controllers"].values() if not ev["available"]]
    for ev in missing:
        lines.append(f"- {ev['label']} not producible: {ev['error']}")
    if missing:
        lines.append("")
    lines += _table2(results)
    lines += _ranking(results)
    lines += _step3(results)
    lines += _hidden(results)
    lines += _margins(results)
    figs = results.get("figures", {})
    if figs:
        lines += ["## Figures", ""]
        for name in figs.values():
            lines.append(f"![{name}]({name})")
            lines.append("")
    lines += [
        "## Definitions",
        "",
        "- *overshoot*: the largest excursion of theta past 0 to the side opposite to theta0, "
        "as a fraction of |theta0|.",
        f"- *oscillations*: crossings of 0 after which theta leaves the {SETTLING_BAND:.0%} band "
        "again; the counts of every zero crossing and of extrema above the band are in "
        "`results.json`.",
        f"- *settling time*: the first time after which |theta| <= {SETTLING_BAND:.0%} |theta0| "
        "for the rest of the window; '-' if not settled in the window.",
        '- *verdict*: see "Hidden modes" above; stable means every judged closed-loop pole is '
        "in the open left half-plane.",
        "",
    ]
    return "\n".join(lines)
