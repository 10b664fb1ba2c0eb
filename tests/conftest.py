"""Shared fixtures: the location of the shared data (tests skip when it is absent)."""

from __future__ import annotations

from pathlib import Path

import pytest
from nodeflow_capture.shared_data import shared_data_dir


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if path is None:
        pytest.skip("shared data not found (set NODEFLOW_DATA or place it at ../shared/data)")
    return path
