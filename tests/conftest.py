"""Fixtures shared by several test modules, and the Hypothesis profiles.

Hypothesis profiles (``HYPOTHESIS_PROFILE`` selects one; ``ci`` is loaded by default, so the
README's ``python -m pytest`` and ``.ci/run`` use it):

- ``ci``: derandomised (the same examples on every run and machine, so CI cannot meet a new
  draw), no example database (nothing read from or written to ``.hypothesis/``), a deadline of
  ``CI_DEADLINE_MS`` per example (a slow example fails and is shown; every numerical search in
  the library is bounded, so none can hang). Every example that ever failed or hung is kept in
  its test as an ``@example``.
- ``explore``: random draws, the database on, no deadline: to look for new failing examples by
  hand (``HYPOTHESIS_PROFILE=explore python -m pytest tests/test_analysis_margins.py``); add
  what it finds as ``@example``.
"""

from __future__ import annotations

import os
from datetime import timedelta

import pytest
from hypothesis import HealthCheck, settings

CI_DEADLINE_MS = 5000
"""Per-example deadline of the ``ci`` profile [ms]: far above any example's cost (the slowest,
a reduction on a random system, takes ~0.3 s on the 2-core machine under load) so that load
cannot make it flaky, and low enough that a runaway example is reported."""

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=timedelta(milliseconds=CI_DEADLINE_MS),
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=200)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def rerun_strict():
    """Misuse of the Rerun API (a wrong type, a component changing type) raises, not warns."""
    import rerun as rr

    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)
