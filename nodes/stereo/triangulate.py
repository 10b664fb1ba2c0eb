"""Triangulating point pairs with a calibrated rig: linear (DLT), then Gauss–Newton on reprojection.

Points are undistorted first; the linear solution (``cv2.triangulatePoints``)
starts a few Gauss–Newton steps per point — all points at once, 3x3 normal
equations — that minimise the squared reprojection error in both views.
The per-point reprojection error (the mean of the two views' pixel errors)
is the confidence.
"""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.geometry import project_with_jacobian
from nodeflow_capture.stereo.calibration import StereoCalibration


def triangulate(
    calibration: StereoCalibration, left: np.ndarray, right: np.ndarray, refine: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """3D points (n, 3) mm in the left camera frame and reprojection errors (n,) px of pixel pairs (n, 2).

    Pairs with a NaN give NaN.
    """
    a = calibration.undistort(left, 0)
    b = calibration.undistort(right, 1)
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    out = np.full((len(a), 3), np.nan)
    error = np.full(len(a), np.nan)
    if not ok.any():
        return out, error
    p1, p2 = calibration.p1, calibration.p2
    h = cv2.triangulatePoints(p1, p2, a[ok].T.astype(np.float64), b[ok].T.astype(np.float64))
    x = (h[:3] / h[3]).T
    for _ in range(refine):
        uv1, j1 = project_with_jacobian(p1, x)
        uv2, j2 = project_with_jacobian(p2, x)
        r = np.concatenate([uv1 - a[ok], uv2 - b[ok]], axis=1)
        jac = np.concatenate([j1, j2], axis=1)
        normal = np.einsum("nki,nkj->nij", jac, jac)
        rhs = np.einsum("nki,nk->ni", jac, r)
        x -= np.linalg.solve(normal, rhs[..., None])[..., 0]
    uv1, _ = project_with_jacobian(p1, x)
    uv2, _ = project_with_jacobian(p2, x)
    out[ok] = x
    error[ok] = 0.5 * (np.linalg.norm(uv1 - a[ok], axis=1) + np.linalg.norm(uv2 - b[ok], axis=1))
    return out, error
