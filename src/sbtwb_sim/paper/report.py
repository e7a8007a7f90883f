"""``report.md`` from the results of :func:`sbtwb_sim.paper.build.build_results`.

Every number in the report is read from the results dict (computed by the command); the only
literals are the paper's own statements, quoted as such.
"""

from __future__ import annotations

from typing import Any

from ..analysis.response import SETTLING_BAND
from ..analysis.verdict import BAND_REL, HIDDEN_TOL
from ..formatting import fmt, fmt_complex
from .claims import IDENTICAL_TOL
from .table2 import NUMERICAL_ZERO, TOLERANCE

__all__ = ["render_report"]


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
    rows = []
    for c in results["claims"]:
        by = {v["variant"]: v for v in c["variants"]}
        rows.append(
            [
                c["id"],
                c["text"],
                c["figure"],
                by["printed"]["status"] if "printed" in by else "-",
                by["computed"]["status"] if "computed" in by else "-",
            ]
        )
    lines += _table(["id", "claim", "figure", "printed controllers", "computed controllers"], rows)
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
        'verbatim), the "computed" one this project\'s reductions of eq. (7); eq. (7) itself is '
        "the printed one in both.",
        "",
    ]
    return lines


def _differences(results: dict[str, Any]) -> list[str]:
    lines = ["## Where the results differ from the paper, and why", ""]
    for c in results["claims"]:
        for v in c["variants"]:
            if v["status"] != "reproduced":
                lines.append(f"- {c['id']} ({v['variant']}) {v['status']}: {v['detail']}")
    lines.append("")
    rank = results.get("dpp_ranking", {})
    if "ranking" in rank:
        top = rank["ranking"][:3]
        lines.append(
            "- **DPP ranking (step 3).** This project ranks the stable poles of eq. (7) by the "
            f"{rank['index_name']}; the first three are "
            + "; ".join(f"{fmt_complex(r['pole'])} (index {fmt(r['index'])})" for r in top)
            + ". The unstable part kept exactly is "
            + _poles(rank["unstable_part"])
            + "."
        )
        for name, entry in rank["paper_kept"].items():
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
                    f"({'all' if ret['all_within'] else 'not all'} within {TOLERANCE:.0%}), so a "
                    "difference in the reduced controller comes from which poles step 3 ranks "
                    "first, not from the triangular realisation or the truncation."
                )
            elif entry.get("retruncation_error"):
                line += f" Re-truncating with them failed: {entry['retruncation_error']}"
            lines.append(line)
        lines.append("")
    ctrl = results["controllers"]
    bt = ctrl.get("printed:paper_bt4")
    full = ctrl.get("printed:paper_r15")
    if bt and full and bt["available"]:
        lines.append(
            "- **R_rb (balancmr).** Its printed poles are "
            + _poles(bt["controller"]["poles"])
            + "; eq. (7)'s unstable and near-origin poles are "
            + _poles([p for p in full["controller"]["poles"] if complex(p).real > -1e-6])
            + ". The printed R_rb does not keep the double integrator (its denominator ends in "
            + fmt(bt["controller"]["den"][-1])
            + " and "
            + fmt(bt["controller"]["den"][-2])
            + " s), and its numerator's leading coefficient is printed as "
            + fmt(bt["controller"]["num"][0])
            + " (the opposite sign of eq. (7)'s high-frequency gain "
            + fmt(full["controller"]["D"])
            + "; kept verbatim). This project's methods all keep "
            "the unstable part exactly and reduce only the stable part, which is why its "
            "computed balanced 4th order is a different controller."
        )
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
        "on U, and neither has this linear analysis (the paper's motor is a 15 V one)."
    )
    lines.append("")
    return lines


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
            f"denominator agrees within {_pct(comp['max_rel_dev_den'])} and its numerator "
            f"within {_pct(comp['max_rel_dev_num'])}: the poles "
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
                f"{_pct(diff)} in their coefficients (Safonov-Chiang's Schur method and balanced "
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
                f"{_pct(comp.get('max_rel_dev_num'))}, in the denominator: "
                f"{_pct(comp.get('max_rel_dev_den'))}."
            )
            lines.append(
                f"Largest judged coefficient deviation: {fmt(comp['max_rel_dev'] * 100, 3)} % "
                f"({'all' if comp['all_within'] else 'not all'} within {TOLERANCE:.0%})."
            )
            lines.append("")
    return lines


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x * 100:.3g} %"


def _ranking(results: dict[str, Any]) -> list[str]:
    rank = results.get("dpp_ranking", {})
    if "ranking" not in rank:
        return []
    lines = ["## DPP: the dominance ranking of eq. (7)'s stable poles", ""]
    rows = [[str(r["rank"]), fmt_complex(r["pole"]), fmt(r["index"])] for r in rank["ranking"]]
    lines += _table(["rank", "pole (a pair once)", rank["index_name"]], rows)
    lines.append("")
    return lines


def _hidden(results: dict[str, Any]) -> list[str]:
    ctrl = results["controllers"]
    full = ctrl["printed:paper_r15"]["verdict"]
    lines = ["## Hidden modes and the near-origin poles", ""]
    lines.append(
        "The plant's zero at s = 0 (computed: " + _poles(results["plant"]["zeros"]) + ") meets "
        "the controller's pole(s) at s = 0. Every closed-loop eigenvalue with |Re| <= band "
        f"(band = {BAND_REL:g} max(1, max |lambda|)) is tested with its spectral projector: its "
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
    band = full["verdict"]["band"]
    plant_rhp = [p for p in results["plant"]["poles"] if complex(p).real > band]
    ctrl_rhp = [p for p in full["controller"]["poles"] if complex(p).real > band]
    ctrl_axis = [p for p in full["controller"]["poles"] if abs(complex(p).real) <= band]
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
