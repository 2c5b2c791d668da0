"""Warnings held back while a result may still be discarded, and given once it is kept."""

from __future__ import annotations

import threading
import warnings

import pytest

from estimation.exceptions import DataWarning, ModelWarning, collected_warnings, warn, warn_all


def test_collected_warnings_are_held_back_and_given_in_order_at_the_callers_line():
    held: list = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with collected_warnings(held):
            warn("first", DataWarning)
            warn("second", ModelWarning)
        assert caught == []
        assert held == [("first", DataWarning), ("second", ModelWarning)]
        warn_all(held)
    assert [(str(w.message), w.category) for w in caught] == held
    assert all(w.filename == __file__ for w in caught)


def test_collecting_in_one_thread_does_not_hold_back_another_threads_warnings():
    held: list = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with collected_warnings(held):
            worker = threading.Thread(target=warn, args=("from the worker", DataWarning))
            worker.start()
            worker.join()
            warn("from the main thread", DataWarning)
    assert [str(w.message) for w in caught] == ["from the worker"]
    assert held == [("from the main thread", DataWarning)]


def test_the_collector_is_reset_when_the_work_raises():
    held: list = []
    with pytest.raises(RuntimeError), collected_warnings(held):
        raise RuntimeError("solver failed")
    with pytest.warns(DataWarning, match="after"):
        warn("after", DataWarning)
    assert held == []
