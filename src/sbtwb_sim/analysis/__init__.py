"""Closed-loop analysis of a controller on the bicycle: the loop, its verdict, margins, response.

- :func:`closed_loop` -- ``u = R(s)(w - y)`` in state space, inputs ``w``, outputs ``[theta, U]``;
  a multi-measurement controller is fed the plant's measured signals (``u = R(s) y_m``).
- :func:`verdict` -- stable / unstable / marginal, hidden on-axis modes reported, not judged.
- :func:`margins` -- gain, phase and delay margins from a dense frequency grid, with a Nyquist
  count that cross-checks the eigenvalues.
- :func:`initial_tilt_response` -- the paper's test (theta0 = pi/180, controller at rest) and
  its metrics.
"""

from __future__ import annotations

from .feedback import closed_loop, loop_transfer, open_loop_matrix
from .frequency import siso_response
from .margins import Margins, loop_response, margins
from .response import Response, initial_tilt_response, tilt_metrics
from .verdict import AxisMode, Verdict, verdict

__all__ = [
    "AxisMode",
    "Margins",
    "Response",
    "Verdict",
    "closed_loop",
    "initial_tilt_response",
    "loop_response",
    "loop_transfer",
    "margins",
    "open_loop_matrix",
    "siso_response",
    "tilt_metrics",
    "verdict",
]
