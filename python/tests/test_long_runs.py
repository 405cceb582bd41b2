"""Long Monte Carlo runs from a notebook: Ctrl-C stops them, a progress callback follows them,
and the thread count is an option that does not change the report."""

import _thread
import threading
import time

import pytest

import tolalloc
from conftest import PROBLEMS

ALLOC = PROBLEMS / "puma560_alloc.toml"


def seconds_until_interrupted(run, after):
    """Runs ``run()`` with a Ctrl-C arriving from another thread ``after`` seconds in; the
    seconds it took to raise ``KeyboardInterrupt``."""
    timer = threading.Timer(after, _thread.interrupt_main)
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run()
    finally:
        timer.cancel()
    return time.monotonic() - started


def test_an_interrupted_verify_returns_promptly_with_keyboard_interrupt():
    # 10^9 robots at 200 poses would take hours; the interrupt arrives after half a second.
    assert seconds_until_interrupted(lambda: tolalloc.verify(ALLOC, samples=10**9), 0.5) < 10


def test_an_interrupted_allocate_verify_raises_keyboard_interrupt():
    assert seconds_until_interrupted(lambda: tolalloc.allocate(ALLOC, verify=10**9), 1.0) < 20


def test_progress_counts_up_to_the_samples():
    seen = []
    tolalloc.verify(ALLOC, samples=50_000, progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1] == (50_000, 50_000)
    assert all(total == 50_000 for _, total in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_an_exception_in_the_progress_callback_stops_the_run():
    class Stop(Exception):
        pass

    def stop(done, total):
        raise Stop(done)

    started = time.monotonic()
    with pytest.raises(Stop):
        tolalloc.verify(ALLOC, samples=10**9, progress=stop)
    assert time.monotonic() - started < 10


def test_the_report_does_not_depend_on_the_thread_count():
    one = tolalloc.verify(ALLOC, samples=20_000, seed=3, threads=1)
    two = tolalloc.verify(ALLOC, samples=20_000, seed=3, threads=2)
    assert one["position"] == two["position"] and one["poses"] == two["poses"]
    with pytest.raises(tolalloc.InputError) as e:
        tolalloc.verify(ALLOC, samples=10, threads=0)
    assert e.value.key == "threads"
