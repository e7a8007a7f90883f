"""``sbtwb paper``: the paper's results regenerated, with what is and is not reproduced.

- :func:`build_results` -- analyse the printed and computed controllers, check the claims.
- :func:`run_paper` -- the same, plus the figures, ``report.md`` and ``results.json``.
"""

from __future__ import annotations

from .build import COMPUTED_ORDERS, PRINTED, build_results, run_paper
from .claims import Claim, check_claims
from .evaluate import Evaluation, evaluate, tilt_deviation

__all__ = [
    "COMPUTED_ORDERS",
    "PRINTED",
    "Claim",
    "Evaluation",
    "build_results",
    "check_claims",
    "evaluate",
    "run_paper",
    "tilt_deviation",
]
