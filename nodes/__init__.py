"""Face-capture nodes for nodeflow (one node per module), registered by entry point."""

from nodeflow_capture.errors import InputError

from nodeflow.errors import report_as_message
from nodeflow.threads import register_thread_pool


def _opencv_threads() -> int:
    import cv2

    return cv2.getNumThreads()


def _set_opencv_threads(count: int) -> None:
    import cv2

    cv2.setNumThreads(count)


report_as_message(InputError)
register_thread_pool("opencv", _opencv_threads, _set_opencv_threads)
