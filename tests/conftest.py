import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


@pytest.fixture
def monkeypatch(monkeypatch):
    """A test that patches the core's functions or constants traces its tiles in this process:
    no worker process would see the patch (a test of the pool turns the pool back on)."""
    from raytrace_addon.core.workers import pool

    monkeypatch.setattr(pool, "enabled", False)
    return monkeypatch
