"""The compiled-kernel loader never makes a caller wait (the compile itself is not run here)."""

from __future__ import annotations

import threading

import pytest

from armctl.kinematics import kernels


@pytest.fixture
def idle_auto(monkeypatch):
    """The loader as a fresh process with numba installed sees it, background start recorded."""
    started: list[str] = []
    monkeypatch.setattr(kernels, "MODE", "auto")
    monkeypatch.setattr(kernels, "_state", "idle")
    monkeypatch.setattr(kernels, "_calls_left", 5)
    monkeypatch.setattr(kernels, "KERNELS", {})
    monkeypatch.setattr(kernels, "_background", lambda: started.append("compile"))
    return started


def test_a_short_computation_never_starts_the_kernels(idle_auto):
    kernels.note_numpy_calls(4)  # a one-shot command: a handful of numpy calls
    assert idle_auto == [] and kernels.state() == "idle"
    assert kernels.get("lm_multi") is None and not kernels.ready()


def test_a_long_computation_starts_them_in_the_background(idle_auto):
    kernels.note_numpy_calls(5)
    for t in threading.enumerate():  # the stub returns at once; wait for its thread
        if t.name == "armctl-kernels":
            t.join(5.0)
    assert idle_auto == ["compile"] and kernels.state() == "loading"
    kernels.note_numpy_calls(100)  # already loading: nothing more is started
    assert idle_auto == ["compile"]


def test_starting_never_waits_for_a_load_in_progress(idle_auto):
    with kernels._lock:  # another thread is loading
        kernels.start()  # returns at once instead of blocking the caller's numpy work
    assert idle_auto == [] and kernels.state() == "idle"


def test_manual_mode_waits_for_load(idle_auto, monkeypatch):
    monkeypatch.setattr(kernels, "MODE", "manual")  # how the test suite runs
    kernels.note_numpy_calls(50)
    assert idle_auto == [] and kernels.state() == "idle"
