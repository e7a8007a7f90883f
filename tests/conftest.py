"""Fixtures shared by several test modules."""

from __future__ import annotations

import pytest


@pytest.fixture
def rerun_strict():
    """Misuse of the Rerun API (a wrong type, a component changing type) raises, not warns."""
    import rerun as rr

    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)
