"""Controllers as C code for a microcontroller: ``sbtwb export``.

- :mod:`.realize`: the loop's discrete controller as fused state space or a biquad cascade;
- :mod:`.csource`: the C99 text of ``IDENT.h`` and ``IDENT.c``;
- :mod:`.build`: compile with ``cc`` and drive the result through ctypes.
"""

from __future__ import annotations

from .build import CompiledController, compile_shared, compiler
from .csource import PRECISIONS, CSource, c_source, identifier
from .realize import FORMS, Realization, cmsis_coefficients, discrete_sos, realize

__all__ = [
    "FORMS",
    "PRECISIONS",
    "CSource",
    "CompiledController",
    "Realization",
    "c_source",
    "cmsis_coefficients",
    "compile_shared",
    "compiler",
    "discrete_sos",
    "identifier",
    "realize",
]
