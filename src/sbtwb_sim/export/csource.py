"""C99 source text of an exported controller: ``IDENT.h`` and ``IDENT.c``.

The generated code uses no dynamic memory and nothing beyond ``<math.h>`` (included; no function
of it is called: the object file has no undefined symbols). Coefficients are ``static const``
tables written with the shortest decimal that rounds back to the same ``float``/``double`` (so the
compiler reads exactly the values Python rounded).

One sample, ``IDENT_step_bounded(s, measurements, u_min, u_max)``, as the loop's
:class:`sbtwb_sim.discrete.LoopController` does it:

0. a measurement that is NaN or +-inf refuses the sample: the state is left untouched,
   ``s->rejected`` counts it, and the last voltage returned for finite measurements
   (``s->applied``, 0 after reset), clamped to this sample's bounds, is returned again;
1. ``[x+; u] = [[A, B], [C, D]] [x; y]`` (``y`` the measurements, in the controller's ``inputs``
   order), row by row;
2. the applied voltage ``u_a = min(max(u, u_min), u_max)``;
3. anti-windup: if ``u_a != u`` (and ``u_a`` is finite), ``x+ += L (u_a - u)`` with the loop's
   gain L (:func:`sbtwb_sim.discrete.anti_windup_gain`: ``"conditioning"`` L = B D^T / D D^T,
   i.e. the state advances with ``e_eff = (u_a - C x) / D`` for one input; ``"back_calculation"``
   the observer gain; ``"none"`` no correction);
4. the unclamped command is kept in ``s->command``, ``u_a`` in ``s->applied``; ``u_a`` is
   returned.

``IDENT_step(s, m)`` is ``IDENT_step_bounded(s, m, -IDENT_SUPPLY_V, IDENT_SUPPLY_V)``.

For ``form = "sos"`` the state is two words per stage of a direct-form-II-transposed cascade in
the coefficient order of CMSIS-DSP's ``arm_biquad_cascade_df2T_f32``; conditioning changes the
input by ``(u_a - u) / D`` with ``D`` the product of the stages' ``b0`` (the same e_eff), and each
stage's output by its share; ``"back_calculation"`` has no meaning in these coordinates.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..errors import InputError
from ..settings import SUPPLY_V, check_supply
from .realize import Realization, cmsis_coefficients

__all__ = ["PRECISIONS", "CSource", "c_source", "identifier"]

PRECISIONS = ("float32", "float64")
_CTYPE = {"float32": "float", "float64": "double"}


def identifier(name: str) -> str:
    """A C identifier from a controller name: every non-identifier character becomes ``_``.

    A name that would start with a digit or an underscore is prefixed with ``c_`` (C
    identifiers cannot start with a digit, and those starting with ``_`` are reserved).
    """
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not ident or ident[0].isdigit() or ident[0] == "_":
        ident = "c_" + ident
    return ident


@dataclass(frozen=True)
class CSource:
    """The two files of an export.

    Attributes
    ----------
    ident : str
        The C prefix (``IDENT``); the files are ``IDENT.h`` and ``IDENT.c``.
    header, source : str
        Their text.
    """

    ident: str
    header: str
    source: str


def _literal(value: float, precision: str) -> str:
    """A C floating constant that rounds to exactly ``value`` in the given precision."""
    v = float(value)
    if not np.isfinite(v):
        raise InputError("a coefficient is not finite", key="controller", value=v)
    if precision == "float32":
        text = str(np.float32(v))
        suffix = "f"
    else:
        text = repr(v)
        suffix = ""
    if "." not in text and "e" not in text and "inf" not in text:
        text += ".0"
    return text + suffix


def _table(values: np.ndarray, precision: str, indent: str = "    ") -> str:
    """A brace-enclosed initialiser (nested for 2-D arrays), four numbers a line."""
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        items = [_literal(v, precision) for v in values]
        lines = [", ".join(items[i : i + 4]) for i in range(0, len(items), 4)]
        return "{" + (",\n" + indent + " ").join(lines) + "}"
    rows = [_table(row, precision, indent + "    ") for row in values]
    return "{\n" + indent + "    " + (",\n" + indent + "    ").join(rows) + "\n" + indent + "}"


def _header(
    r: Realization,
    ident: str,
    name: str,
    precision: str,
    supply_v: float,
    rate_hz: float,
    anti_windup: str,
    n_words: int,
) -> str:
    real = _CTYPE[precision]
    guard = f"{ident.upper()}_H"
    if r.form == "ss":
        state_doc = "the controller state x[k]"
    else:
        state_doc = "d1, d2 of each stage (CMSIS pState order)"
    form = "state space" if r.form == "ss" else f"biquad cascade ({n_words // 2} stages)"
    return f"""\
/* {ident}.h: controller "{name}" exported by sbtwb-sim {__version__}.
 *
 * Discrete time ({r.discrete.method}, {rate_hz!r} Hz), {form}, {real}, anti-windup
 * "{anti_windup}". C99, no dynamic memory, only <math.h>.
 *
 * {ident}_step(s, measurements) takes the {ident}_N_INPUTS measurements in the order of the
 * controller's inputs (for a tilt controller the tilt error w - theta_measured [rad]) and
 * returns the voltage to apply [V], clamped to +-{ident}_SUPPLY_V with the anti-windup inside.
 * {ident}_step_bounded does the same for the bounds [u_min, u_max] of this sample (for example
 * a current-limited driver); u_min <= u_max.
 *
 * A sample with a measurement that is NaN or +-inf is refused: the state is left untouched,
 * s->rejected counts it, and the last voltage returned for finite measurements (0 after
 * {ident}_reset), clamped to this sample's bounds, is returned again. The next finite sample
 * continues from the untouched state. (Compile without -ffast-math: the test is v - v == 0.)
 */
#ifndef {guard}
#define {guard}

#ifdef __cplusplus
extern "C" {{
#endif

#define {ident}_N_INPUTS {r.n_inputs}
#define {ident}_INPUTS "{",".join(r.inputs)}" /* measurements[0], [1], ... */
#define {ident}_N_STATES {n_words}
#define {ident}_RATE_HZ {float(rate_hz)!r}
#define {ident}_SUPPLY_V {float(supply_v)!r}
#define {ident}_DISCRETIZATION "{r.discrete.method}"
#define {ident}_ANTI_WINDUP "{anti_windup}"
#define {ident}_REJECTS_NONFINITE 1 /* see s->rejected */

typedef {real} {ident}_real;

typedef struct {{
    {real} x[{max(n_words, 1)}]; /* {state_doc} */
    {real} command; /* the last command before the clamp [V] */
    {real} applied; /* the last voltage returned for finite measurements [V] */
    unsigned int rejected; /* samples refused for a non-finite measurement since reset */
}} {ident}_state;

void {ident}_reset({ident}_state *s);
{real} {ident}_step({ident}_state *s, const {real} *measurements);
{real} {ident}_step_bounded({ident}_state *s, const {real} *measurements, {real} u_min,
    {real} u_max);

#ifdef __cplusplus
}}
#endif

#endif /* {guard} */
"""


def _clamp() -> str:
    return """\
    ua = u;
    if (ua > u_max) {
        ua = u_max;
    }
    if (ua < u_min) {
        ua = u_min;
    }
"""


def _reject(condition: str, indent: str = "    ") -> str:
    """Refuse a sample whose measurement is not finite: count it, return the held output."""
    body = [
        f"if ({condition}) {{",
        "    s->rejected += 1u;",
        "    ua = s->applied;",
        "    if (ua > u_max) {",
        "        ua = u_max;",
        "    }",
        "    if (ua < u_min) {",
        "        ua = u_min;",
        "    }",
        "    return ua;",
        "}",
    ]
    return "\n".join(indent + line for line in body)


def _finite_test(value: str, zero: str) -> str:
    """A C condition true when ``value`` is NaN or +-inf (no call into <math.h>)."""
    return f"!({value} - {value} == {zero})"


def _ss_body(r: Realization, ident: str, precision: str) -> str:
    real = _CTYPE[precision]
    dc = r.discrete
    n, m = dc.order, r.n_inputs
    zero = _literal(0.0, precision)
    parts = []
    if n:
        parts.append(f"static const {real} {ident}_A[{n}][{n}] = {_table(dc.A, precision)};\n")
        parts.append(f"static const {real} {ident}_B[{n}][{m}] = {_table(dc.B, precision)};\n")
        parts.append(f"static const {real} {ident}_C[{n}] = {_table(dc.C[0], precision)};\n")
    parts.append(f"static const {real} {ident}_D[{m}] = {_table(dc.D[0], precision)};\n")
    if r.gain is not None:
        parts.append(f"static const {real} {ident}_L[{n}] = {_table(r.gain, precision)};\n")
    reset = (
        f"    int i;\n    for (i = 0; i < {n}; ++i) {{\n        s->x[i] = {zero};\n    }}\n"
        if n
        else ""
    )
    parts.append(
        f"\nvoid {ident}_reset({ident}_state *s)\n{{\n{reset}    s->command = {zero};\n"
        f"    s->applied = {zero};\n    s->rejected = 0u;\n}}\n"
    )
    body = [f"    const {real} *y = measurements;", f"    {real} u = {zero};", f"    {real} ua;"]
    if n:
        body += [f"    {real} xn[{n}];", "    int i;"]
    body.append("    int j;")
    body.append(
        f"    for (j = 0; j < {m}; ++j) {{\n"
        + _reject(_finite_test("y[j]", zero), "        ")
        + "\n    }"
    )
    if n:
        # [x+; u] = [[A, B], [C, D]] [x; y], row by row, as the loop's fused product
        body.append(
            f"    for (i = 0; i < {n}; ++i) {{\n        {real} acc = {zero};\n"
            f"        for (j = 0; j < {n}; ++j) {{\n"
            f"            acc += {ident}_A[i][j] * s->x[j];\n        }}\n"
            f"        for (j = 0; j < {m}; ++j) {{\n"
            f"            acc += {ident}_B[i][j] * y[j];\n        }}\n"
            f"        xn[i] = acc;\n    }}\n"
            f"    for (j = 0; j < {n}; ++j) {{\n        u += {ident}_C[j] * s->x[j];\n    }}"
        )
    body.append(f"    for (j = 0; j < {m}; ++j) {{\n        u += {ident}_D[j] * y[j];\n    }}")
    body.append(_clamp().rstrip("\n"))
    if r.gain is not None:
        body.append(
            f"    if (ua != u && ua - ua == {zero}) {{\n"
            f"        for (i = 0; i < {n}; ++i) {{\n"
            f"            xn[i] += {ident}_L[i] * (ua - u);\n        }}\n    }}"
        )
    if n:
        body.append(f"    for (i = 0; i < {n}; ++i) {{\n        s->x[i] = xn[i];\n    }}")
    body.append("    s->command = u;\n    s->applied = ua;\n    return ua;")
    parts.append(_step_bounded(ident, real, "\n".join(body)))
    return "".join(parts)


def _step_bounded(ident: str, real: str, body: str) -> str:
    return (
        f"\n{real} {ident}_step_bounded({ident}_state *s, const {real} *measurements, "
        f"{real} u_min,\n    {real} u_max)\n{{\n{body}\n}}\n"
    )


def _sos_body(r: Realization, ident: str, precision: str) -> str:
    real = _CTYPE[precision]
    assert r.sos is not None
    coef = cmsis_coefficients(r.sos)
    ns = coef.shape[0]
    zero = _literal(0.0, precision)
    # prefix products of b0: stage k's output moves by gain[k] per unit of input
    gain = np.cumprod(coef[:, 0])
    parts = [
        "/* CMSIS-DSP arm_biquad_cascade_df2T_f32 order: b0, b1, b2, -a1, -a2 per stage. */\n",
        f"static const {real} {ident}_SOS[{5 * ns}] = {_table(coef.ravel(), precision)};\n",
    ]
    condition = r.anti_windup == "conditioning" and gain[-1] != 0.0
    if condition:
        parts.append(f"static const {real} {ident}_GAIN[{ns}] = {_table(gain, precision)};\n")
    parts.append(
        f"\nvoid {ident}_reset({ident}_state *s)\n{{\n    int i;\n"
        f"    for (i = 0; i < {2 * ns}; ++i) {{\n        s->x[i] = {zero};\n    }}\n"
        f"    s->command = {zero};\n    s->applied = {zero};\n    s->rejected = 0u;\n}}\n"
    )
    body = [
        f"    const {real} *c = {ident}_SOS;",
        f"    {real} y[{ns}];",
        f"    {real} v = measurements[0];",
        f"    {real} e = v;",
        f"    {real} u, ua, in;",
        "    int k;",
        _reject(_finite_test("v", zero)),
        f"    for (k = 0; k < {ns}; ++k, c += 5) {{\n"
        "        y[k] = c[0] * v + s->x[2 * k];\n        v = y[k];\n    }",
        "    u = v;",
        _clamp().rstrip("\n"),
    ]
    if condition:
        body.append(
            f"    if (ua != u) {{\n        {real} de = (ua - u) / {ident}_GAIN[{ns - 1}];\n"
            f"        e += de;\n        for (k = 0; k < {ns}; ++k) {{\n"
            f"            y[k] += {ident}_GAIN[k] * de;\n        }}\n    }}"
        )
    body += [
        f"    c = {ident}_SOS;",
        "    in = e;",
        f"    for (k = 0; k < {ns}; ++k, c += 5) {{\n"
        "        s->x[2 * k] = c[1] * in + s->x[2 * k + 1];\n"
        "        s->x[2 * k] += c[3] * y[k];\n"
        "        s->x[2 * k + 1] = c[2] * in;\n"
        "        s->x[2 * k + 1] += c[4] * y[k];\n"
        "        in = y[k];\n    }",
        "    s->command = u;\n    s->applied = ua;\n    return ua;",
    ]
    parts.append(_step_bounded(ident, real, "\n".join(body)))
    return "".join(parts)


def _check_poles(r: Realization, precision: str) -> None:
    """Refuse coefficients whose rounding loses a pole (:func:`.precision.lost_poles`)."""
    from .precision import lost_poles

    lost = lost_poles(r, precision)
    if lost:
        p, q = lost[0]
        tau = 1.0 / (r.rate_hz * abs(1.0 - p))
        raise InputError(
            f"the {precision} coefficients lose {len(lost)} discrete pole(s) at {r.rate_hz:g} "
            f"Hz: z = {_z(p)} (time constant {tau:.3g} s) rounds to z = {_z(q)} (a lower "
            "rate, the other form or float64 keeps it)",
            key="precision",
            value=precision,
        )


def _z(z: complex) -> str:
    """A pole for a message: 10 significant digits, the imaginary part only when there is one."""
    return f"{z.real:.10g}" if z.imag == 0.0 else f"{z.real:.10g}{z.imag:+.3g}j"


def c_source(
    r: Realization,
    name: str,
    *,
    precision: str = "float32",
    supply_v: float = SUPPLY_V,
) -> CSource:
    """The header and source text of an exported controller.

    Parameters
    ----------
    r : Realization
        From :func:`sbtwb_sim.export.realize.realize`.
    name : str
        The controller's name; ``IDENT = identifier(name)``.
    precision : {"float32", "float64"}
        ``REAL`` is ``float`` or ``double``; the coefficients are rounded to it.
    supply_v : float
        The supply voltage [V] ``IDENT_step`` clamps to.

    Raises
    ------
    InputError
        An unknown precision, a bad supply, or coefficients whose rounding to ``precision``
        loses a discrete pole (:func:`sbtwb_sim.export.precision.lost_poles`).
    """
    if precision not in PRECISIONS:
        raise InputError(
            f"unknown precision (known: {', '.join(PRECISIONS)})",
            key="precision",
            value=precision,
        )
    check_supply(supply_v, "supply_v", unlimited=False)
    _check_poles(r, precision)
    ident = identifier(name)
    real = _CTYPE[precision]
    rate_hz = r.rate_hz
    n_words = r.order if r.form == "ss" else 2 * (r.sos.shape[0] if r.sos is not None else 0)
    header = _header(r, ident, name, precision, supply_v, rate_hz, r.anti_windup, n_words)
    body = (_ss_body if r.form == "ss" else _sos_body)(r, ident, precision)
    source = (
        f'/* {ident}.c: controller "{name}" exported by sbtwb-sim {__version__}; '
        f"see {ident}.h. */\n"
        f'#include <math.h>\n#include "{ident}.h"\n\n{body}\n'
        f"{real} {ident}_step({ident}_state *s, const {real} *measurements)\n{{\n"
        f"    return {ident}_step_bounded(s, measurements, -{ident}_SUPPLY_V, {ident}_SUPPLY_V);\n"
        f"}}\n"
    )
    return CSource(ident, header, source)
