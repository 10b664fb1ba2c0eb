"""Thread limits: a run limits every registered pool and gives it back its count after."""

from __future__ import annotations

from nodeflow import threads
from nodeflow.threads import limit_threads, register_thread_pool


def test_a_registered_pool_is_limited_inside_and_restored_after(monkeypatch):
    monkeypatch.setattr(threads, "POOLS", {})
    count = {"now": 8}
    register_thread_pool("fake", lambda: count["now"], lambda n: count.update(now=n))
    with limit_threads(1):
        assert count["now"] == 1
    assert count["now"] == 8
    with limit_threads(None):
        assert count["now"] == 8


def test_the_count_is_restored_when_the_block_fails(monkeypatch):
    monkeypatch.setattr(threads, "POOLS", {})
    count = {"now": 4}
    register_thread_pool("fake", lambda: count["now"], lambda n: count.update(now=n))
    try:
        with limit_threads(2):
            raise RuntimeError("a node failed")
    except RuntimeError:
        pass
    assert count["now"] == 4


def test_the_face_package_registers_opencv_and_a_run_uses_one_thread():
    import cv2
    import nodeflow_capture  # noqa: F401  (registers OpenCV's pool)

    assert "opencv" in threads.POOLS
    before = cv2.getNumThreads()
    with limit_threads(1):
        assert cv2.getNumThreads() == 1
    assert cv2.getNumThreads() == before
