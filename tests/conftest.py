"""Shared fixtures: the real records under ../shared/records (skipped when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
RECORDS = Path(os.environ.get("QUAKEDRIVE_RECORDS", ROOT.parent / "shared" / "records"))


@pytest.fixture(scope="session")
def records_dir() -> Path:
    """The shared real records; the test skips when the folder is absent (a user's clone)."""
    if not RECORDS.is_dir():
        pytest.skip(f"real records not found at {RECORDS} (set QUAKEDRIVE_RECORDS)")
    return RECORDS
