"""Fixtures shared by the CLI tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def headless(monkeypatch, tmp_path):
    """No display (matplotlib's Agg backend) and a fresh working folder for written files."""
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A fresh working folder (the current directory) with its own port-lock folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    return tmp_path
