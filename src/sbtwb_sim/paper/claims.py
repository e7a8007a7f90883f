"""The paper's claims, each checked on the printed and on the computed controllers.

A claim is *reproduced* when the stated property holds for the analysed controllers, *not
reproduced* when it does not, and *cannot be evaluated* when a controller it needs does not
exist (e.g. this project's reduction cannot produce that order). The criteria are fixed here,
before any comparison, and are not tuned:

- "almost identical" responses: ``max_t |theta_a - theta_b| <= IDENTICAL_TOL * theta0``
  (5 % of the initial tilt at every sample of the 5 s window);
- "stable" / "cannot maintain the balance": the closed-loop verdict
  (:func:`sbtwb_sim.analysis.verdict`);
- "more oscillations", "larger overshoot": the metrics of :mod:`sbtwb_sim.analysis.response`,
  compared strictly.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .evaluate import Evaluation, tilt_deviation

__all__ = ["IDENTICAL_TOL", "PAPER_OSCILLATIONS", "Claim", "check_claims"]

IDENTICAL_TOL = 0.05
"""Largest tilt difference, as a fraction of theta0, for "almost identical" responses."""

PAPER_OSCILLATIONS = {4: 4, 5: 3}
"""The paper's counts of oscillations (Section V.C): 4 for the 4th order, 3 for the 5th."""

REPRODUCED, NOT_REPRODUCED, CANNOT = "reproduced", "not reproduced", "cannot be evaluated"


@dataclass
class Claim:
    """One claim of the paper and its outcome per variant (printed / computed controllers)."""

    id: str
    text: str
    figure: str
    variants: list[dict[str, Any]] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``reproduced`` / ``not reproduced`` / ``cannot be evaluated`` / ``mixed``."""
        seen = {v["status"] for v in self.variants}
        return seen.pop() if len(seen) == 1 else "mixed"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly dict."""
        return {
            "id": self.id,
            "text": self.text,
            "figure": self.figure,
            "status": self.status,
            "variants": self.variants,
        }


def _v(name: str, status: str, detail: str, **numbers: Any) -> dict[str, Any]:
    return {"variant": name, "status": status, "detail": detail, "numbers": numbers}


def _missing(name: str, evs: list[Evaluation]) -> dict[str, Any] | None:
    gone = [e for e in evs if not e.available]
    if not gone:
        return None
    detail = "; ".join(f"{e.label}: {e.error}" for e in gone)
    return _v(name, CANNOT, detail)


def _status(ok: bool) -> str:
    return REPRODUCED if ok else NOT_REPRODUCED


def _verdict_is(expected: bool) -> Callable[[str, Evaluation], dict[str, Any]]:
    """A claim check: reproduced when the closed-loop verdict's ``stable`` is ``expected``."""

    def check(vname: str, e: Evaluation) -> dict[str, Any]:
        assert e.verdict is not None
        return _v(
            vname,
            _status(e.verdict.stable is expected),
            f"{e.label}: {e.verdict.text}",
            label=e.verdict.label,
            max_real_part=e.verdict.max_real_part,
        )

    return check


def _identical(vname: str, full: Evaluation, e5: Evaluation) -> dict[str, Any]:
    """C1: the 5th order's tilt stays within ``IDENTICAL_TOL`` theta0 of the 15th's."""
    dev = tilt_deviation(e5, full)
    return _v(
        vname,
        _status(dev <= IDENTICAL_TOL),
        f"max |theta_5 - theta_15| = {dev:.3g} theta0 (criterion <= {IDENTICAL_TOL:g} theta0)",
        deviation_over_theta0=dev,
    )


def _deviates(vname: str, full: Evaluation, e5: Evaluation, e4: Evaluation) -> dict[str, Any]:
    """C3: the 4th order deviates more from the 15th than the 5th does."""
    d5, d4 = tilt_deviation(e5, full), tilt_deviation(e4, full)
    return _v(
        vname,
        _status(d4 > d5),
        f"max deviation from the 15th: 4th {d4:.3g} theta0, 5th {d5:.3g} theta0",
        deviation4_over_theta0=d4,
        deviation5_over_theta0=d5,
    )


def _oscillations(vname: str, e5: Evaluation, e4: Evaluation) -> dict[str, Any]:
    """C4: the 4th order oscillates more than the 5th."""
    assert e5.response is not None and e4.response is not None
    o5, o4 = e5.response.oscillations, e4.response.oscillations
    same = o4 == PAPER_OSCILLATIONS[4] and o5 == PAPER_OSCILLATIONS[5]
    return _v(
        vname,
        _status(o4 > o5),
        f"oscillations: 4th {o4}, 5th {o5} (paper: {PAPER_OSCILLATIONS[4]} and "
        f"{PAPER_OSCILLATIONS[5]}; the counts {'match' if same else 'differ'}); extrema: "
        f"4th {e4.response.extrema}, 5th {e5.response.extrema}; zero crossings: 4th "
        f"{e4.response.zero_crossings}, 5th {e5.response.zero_crossings}",
        oscillations4=o4,
        oscillations5=o5,
        counts_match_paper=same,
    )


def _overshoot(vname: str, e5: Evaluation, e4: Evaluation) -> dict[str, Any]:
    """C5: the 4th order overshoots more than the 5th."""
    assert e5.response is not None and e4.response is not None
    s5, s4 = e5.response.overshoot, e4.response.overshoot
    p5, p4 = e5.response.peak_abs_tilt_rad, e4.response.peak_abs_tilt_rad
    return _v(
        vname,
        _status(s4 > s5),
        f"overshoot (past 0, fraction of theta0): 4th {s4:.4g}, 5th {s5:.4g}; peak |theta|: "
        f"4th {p4:.4g} rad, 5th {p5:.4g} rad",
        overshoot4=s4,
        overshoot5=s5,
    )


def _balances(vname: str, e4: Evaluation, bt: Evaluation, sc: Evaluation) -> dict[str, Any]:
    """C9: DPP's 4th order is stable while balanced truncation's and Schur's are not."""
    assert e4.verdict and bt.verdict and sc.verdict
    ok = e4.verdict.stable is True and bt.verdict.stable is False and sc.verdict.stable is False
    return _v(
        vname,
        _status(ok),
        f"DPP 4th: {e4.verdict.label}; balanced 4th: {bt.verdict.label}; Schur 4th: "
        f"{sc.verdict.label}",
        dpp4=e4.verdict.label,
        bt4=bt.verdict.label,
        schur4=sc.verdict.label,
    )


_STABLE = _verdict_is(True)
_FAILS = _verdict_is(False)

_CLAIMS: tuple[tuple[str, str, str, tuple[str, ...], Callable[..., dict[str, Any]]], ...] = (
    (
        "C1",
        "The 5th-order controller's response is almost identical to the 15th's.",
        "Fig. 5",
        ("full", "dpp5"),
        _identical,
    ),
    (
        "C2",
        "The 4th-order DPP controller keeps the bicycle balanced (stable).",
        "Fig. 5, 9",
        ("dpp4",),
        _STABLE,
    ),
    (
        "C3",
        "The 4th order's response deviates slightly more from the 15th's than the 5th's does.",
        "Fig. 5",
        ("full", "dpp5", "dpp4"),
        _deviates,
    ),
    (
        "C4",
        "The 4th-order controller gives more oscillations than the 5th (paper: 4 against 3).",
        "Fig. 5",
        ("dpp5", "dpp4"),
        _oscillations,
    ),
    (
        "C5",
        "The 4th-order controller gives a larger maximum overshoot than the 5th.",
        "Fig. 5",
        ("dpp5", "dpp4"),
        _overshoot,
    ),
    (
        "C6",
        "The 3rd-order DPP controller cannot keep the bicycle balanced (unstable).",
        "Fig. 6",
        ("dpp3",),
        _FAILS,
    ),
    (
        "C7",
        "Balanced truncation's 4th-order controller (balancmr, R_rb) cannot keep the "
        "bicycle balanced.",
        "Fig. 8",
        ("bt4",),
        _FAILS,
    ),
    (
        "C8",
        "The Schur method's 4th-order controller (R_rc) cannot keep the bicycle balanced.",
        "Fig. 8",
        ("schur4",),
        _FAILS,
    ),
    (
        "C8h",
        "The Hankel-norm 4th-order controller (the text names hankelmr) cannot keep "
        "the bicycle balanced.",
        "Fig. 8",
        ("hankel4",),
        _FAILS,
    ),
    (
        "C9",
        "DPP's 4th-order controller balances the bicycle while the balanced-truncation "
        "and Schur 4th-order controllers do not (the paper's conclusion).",
        "Fig. 8, 9",
        ("dpp4", "bt4", "schur4"),
        _balances,
    ),
)
"""Each claim: id, text, figure, the roles it needs and its check."""


def check_claims(
    evals: Mapping[str, Evaluation],
    variants: Mapping[str, Mapping[str, str]],
) -> list[Claim]:
    """Check every claim.

    Parameters
    ----------
    evals : mapping key -> Evaluation
        All analysed controllers.
    variants : mapping variant -> role -> key
        For each variant (``"printed"``, ``"computed"``) the key of each role: ``full``,
        ``dpp5``, ``dpp4``, ``dpp3``, ``bt4``, ``schur4`` and optionally ``hankel4``.
    """
    claims: list[Claim] = []
    for cid, text, figure, roles, test in _CLAIMS:
        claim = Claim(cid, text, figure)
        for vname, keys in variants.items():
            if not all(r in keys for r in roles):
                continue
            evs = [evals[keys[r]] for r in roles]
            claim.variants.append(_missing(vname, evs) or test(vname, *evs))
        claims.append(claim)
    return claims
