"""Stereo calibration from chessboard image pairs (OpenCV), and rendering such pairs for a known rig.

``calibrate_pairs`` finds the inner corners in every pair (``findChessboardCornersSB``,
sub-pixel), calibrates each camera, then the pair with the intrinsics fixed
(``stereoCalibrate``); pairs where either view misses the board are skipped
and named. ``render_board`` draws what a pinhole camera sees of a board in a
known pose, exactly (a homography of a finely drawn board), so a test can
calibrate a rig whose truth it knows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.stereo.calibration import StereoCalibration


def board_points(pattern: tuple[int, int], square_mm: float) -> np.ndarray:
    """(cols * rows, 3) float32 inner-corner positions on the board plane (z = 0), mm, row by row."""
    cols, rows = pattern
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2)
    return np.column_stack([grid * square_mm, np.zeros(len(grid))]).astype(np.float32)


def find_corners(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """(cols * rows, 2) float32 sub-pixel inner corners, or None when the board is not found."""
    found, corners = cv2.findChessboardCornersSB(gray, pattern, flags=cv2.CALIB_CB_ACCURACY)
    return corners.reshape(-1, 2).astype(np.float32) if found else None


@dataclass
class CalibrationReport:
    """What calibrating used: the pairs, the ones skipped, each camera's RMS error (px)."""

    used: list[str]
    skipped: list[str]
    rms_left: float
    rms_right: float
    rms_stereo: float


def _read_gray(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise InputError(f"{path}: not a readable image")
    return image


def calibrate_pairs(
    left: list[Path], right: list[Path], pattern: tuple[int, int], square_mm: float
) -> tuple[StereoCalibration, CalibrationReport]:
    """Calibrate a stereo rig from image pairs (``left[i]`` with ``right[i]``) of a chessboard."""
    if len(left) != len(right):
        raise InputError(f"calibration needs pairs: {len(left)} left images but {len(right)} right images")
    if not left:
        raise InputError("calibration: no images given")
    objects, left_pts, right_pts, used, skipped = [], [], [], [], []
    size = None
    board = board_points(pattern, square_mm)
    for a, b in zip(left, right, strict=True):
        ga, gb = _read_gray(a), _read_gray(b)
        if ga.shape != gb.shape or (size is not None and ga.shape[::-1] != size):
            raise InputError(f"calibration: {a} and {b} are not the same size as the other images")
        size = ga.shape[::-1]
        ca, cb = find_corners(ga, pattern), find_corners(gb, pattern)
        if ca is None or cb is None:
            skipped.append(f"{a.name}/{b.name}")
            continue
        objects.append(board)
        left_pts.append(ca)
        right_pts.append(cb)
        used.append(f"{a.name}/{b.name}")
    if len(used) < 3:
        raise InputError(
            f"calibration: the {pattern[0]}x{pattern[1]} board was found in both views of only "
            f"{len(used)} pairs (need at least 3); skipped: {', '.join(skipped) or 'none'}"
        )
    rms1, k1, d1, _, _ = cv2.calibrateCamera(objects, left_pts, size, None, None)
    rms2, k2, d2, _, _ = cv2.calibrateCamera(objects, right_pts, size, None, None)
    rms, k1, d1, k2, d2, r, t, _, _ = cv2.stereoCalibrate(
        objects,
        left_pts,
        right_pts,
        k1,
        d1,
        k2,
        d2,
        size,
        flags=cv2.CALIB_FIX_INTRINSIC,
        criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 200, 1e-9),
    )
    calibration = StereoCalibration(
        k1, d1.ravel(), k2, d2.ravel(), r, t.ravel(), (int(size[0]), int(size[1])), float(rms)
    )
    return calibration, CalibrationReport(used, skipped, float(rms1), float(rms2), float(rms))


def render_board(
    k: np.ndarray,
    r: np.ndarray,
    t: np.ndarray,
    size: tuple[int, int],
    pattern: tuple[int, int],
    square_mm: float,
    px_per_mm: float = 4.0,
    supersample: int = 4,
) -> np.ndarray:
    """(H, W) uint8: what camera k sees of a board posed at (r, t) (board frame → camera), exactly.

    The board (one white square's margin around ``pattern + 1`` squares) is
    drawn at ``px_per_mm`` and mapped by the plane's homography at
    ``supersample`` times the resolution, then box-filtered down, so edges
    are anti-aliased as a camera's pixels would integrate them.
    """
    cols, rows = pattern[0] + 1, pattern[1] + 1
    sq = round(square_mm * px_per_mm)
    board = np.full(((rows + 2) * sq, (cols + 2) * sq), 255, np.uint8)
    for i in range(rows):
        for j in range(cols):
            if (i + j) % 2 == 0:
                board[(i + 1) * sq : (i + 2) * sq, (j + 1) * sq : (j + 2) * sq] = 0
    scale = square_mm / sq
    origin = 2 * square_mm
    texture_to_board = np.array(
        [[scale, 0, 0.5 * scale - origin], [0, scale, 0.5 * scale - origin], [0, 0, 1]]
    )
    s = supersample
    to_fine = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1.0]])
    homography = to_fine @ k @ np.column_stack([r[:, 0], r[:, 1], np.ravel(t)]) @ texture_to_board
    w, h = size
    fine = cv2.warpPerspective(board, homography, (w * s, h * s), flags=cv2.INTER_LINEAR, borderValue=128)
    return cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA)
