"""Shared by the test files."""
import threading

import pytest


@pytest.fixture
def in_threads():
    """in_threads(fn, n) -> [fn(0), ..., fn(n - 1)], each call in its own Python thread, all started
    before any is joined (with the GIL released in the calls, they run side by side)."""

    def run(fn, n):
        results = [None] * n

        def work(i):
            results[i] = fn(i)

        threads = [threading.Thread(target=work, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        return results

    return run
