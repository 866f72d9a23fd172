"""Fixtures of the I/O tests: small records built in code with random data."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from io_helpers import make_record  # noqa: E402

from workbench.record import TestRecord  # noqa: E402


@pytest.fixture
def record() -> TestRecord:
    return make_record()


@pytest.fixture
def tmp(tmp_path: Path) -> Path:
    return tmp_path
