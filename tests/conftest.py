"""Shared fixtures."""

import pytest


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A fresh cwd per test; nothing may be written into it (JSBSim output is disabled)."""
    monkeypatch.chdir(tmp_path)
    yield
    assert list(tmp_path.iterdir()) == []
