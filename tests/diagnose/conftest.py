"""Fixtures of the gap-diagnosis tests (helpers in :mod:`diag_helpers`)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from diag_helpers import lab_setup  # noqa: E402


@pytest.fixture(scope="session")
def lab():
    """The nominal Rollo model, the library and a reduced-model engine with the default lab
    campaign's test DOFs and sensors (shared cache: built once per session)."""
    return lab_setup()
