"""Shared by the client tests: where the repository is, and what to do when a client is not installed."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def missing_tool(reason: str):
    """Skip when a client is not installed here; in CI (CI=true) a missing client is a failure."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI must install it: see .ci/setup-gltf.sh)")
    pytest.skip(reason)
