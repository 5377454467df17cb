"""Shared fixtures."""

from __future__ import annotations

import pytest

from twolink_pin import PAPER_GRAVITY, load_two_link


@pytest.fixture(scope="session")
def paper_arm():
    """The bundled two-link arm with the paper's gravity (10 m/s^2)."""
    return load_two_link(gravity=PAPER_GRAVITY)
