"""A calibrated stereo rig, read and written as OpenCV FileStorage YAML.

The file holds ``K1, D1, K2, D2`` (intrinsics and distortion of the left and
right cameras), ``R, T`` (the right camera's pose: x_right = R x_left + T, in
mm), ``image_size`` (width, height), ``rms`` (the stereo calibration's RMS
reprojection error, px) and, where rectified, ``R1, R2, P1, P2, Q``. Points in
3D are in the left camera frame, mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from nodes.errors import InputError


@dataclass(frozen=True)
class StereoCalibration:
    """Intrinsics, distortion and relative pose of two cameras.

    Attributes
    ----------
    K1, K2 : (3, 3) float64, px
    D1, D2 : (k,) float64 — OpenCV distortion coefficients (k = 4, 5, 8, 12 or 14)
    R : (3, 3) float64
    T : (3,) float64, mm
    image_size : (int, int) — width, height, px
    rms : float — RMS reprojection error of the calibration, px (NaN when not calibrated)
    """

    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    image_size: tuple[int, int]
    rms: float = float("nan")

    @property
    def p1(self) -> np.ndarray:
        """(3, 4) projection matrix of the left camera (undistorted pixels)."""
        return self.K1 @ np.hstack([np.eye(3), np.zeros((3, 1))])

    @property
    def p2(self) -> np.ndarray:
        """(3, 4) projection matrix of the right camera (undistorted pixels)."""
        return self.K2 @ np.hstack([self.R, self.T.reshape(3, 1)])

    @property
    def baseline_mm(self) -> float:
        return float(np.linalg.norm(self.T))

    def rectification(self) -> dict[str, np.ndarray]:
        """``R1, R2, P1, P2, Q`` of ``cv2.stereoRectify`` (no scaling: alpha 0)."""
        r1, r2, p1, p2, q, _, _ = cv2.stereoRectify(
            self.K1,
            self.D1,
            self.K2,
            self.D2,
            self.image_size,
            self.R,
            self.T.reshape(3, 1),
            flags=cv2.CALIB_ZERO_DISPARITY,
            alpha=0,
        )
        return {"R1": r1, "R2": r2, "P1": p1, "P2": p2, "Q": q}

    def check_size(self, size: tuple[int, int], where: str) -> None:
        """Raise a clear error when frames of ``size`` (width, height) do not match the calibration."""
        if tuple(size) != tuple(self.image_size):
            raise InputError(
                f"{where}: frames are {size[0]}x{size[1]} but the calibration is for "
                f"{self.image_size[0]}x{self.image_size[1]}"
            )

    def save(self, path: str | Path) -> None:
        """Write the OpenCV FileStorage YAML (with the rectification)."""
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        if not fs.isOpened():
            raise InputError(f"cannot write {path}")
        for name in ("K1", "D1", "K2", "D2", "R"):
            fs.write(name, np.asarray(getattr(self, name), np.float64))
        fs.write("T", self.T.reshape(3, 1))
        fs.write("image_size", np.array(self.image_size, np.int32).reshape(1, 2))
        fs.write("rms", float(self.rms))
        for name, value in self.rectification().items():
            fs.write(name, value)
        fs.release()

    @classmethod
    def load(cls, path: str | Path) -> StereoCalibration:
        """Read a file written by :meth:`save` or ``nodeflow calibrate`` (or any with the same keys)."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"calibration {path}: no such file")
        try:
            fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        except cv2.error as exc:
            raise InputError(
                f"calibration {path}: not an OpenCV FileStorage file ({exc.msg.strip()})"
            ) from None
        if not fs.isOpened():
            raise InputError(f"calibration {path}: not an OpenCV FileStorage file")
        try:
            values = {}
            for name in ("K1", "D1", "K2", "D2", "R", "T", "image_size"):
                node = fs.getNode(name)
                if node.empty():
                    raise InputError(f"calibration {path}: '{name}' is missing")
                values[name] = node.mat()
                if values[name] is None:
                    raise InputError(f"calibration {path}: '{name}' is not a matrix")
            rms_node = fs.getNode("rms")
            rms = float(rms_node.real()) if not rms_node.empty() else float("nan")
        finally:
            fs.release()
        shapes = {"K1": (3, 3), "K2": (3, 3), "R": (3, 3)}
        for name, shape in shapes.items():
            if values[name].shape != shape:
                raise InputError(f"calibration {path}: '{name}' is {values[name].shape}, not {shape}")
        if values["T"].size != 3 or values["image_size"].size != 2:
            raise InputError(f"calibration {path}: 'T' must have 3 values and 'image_size' 2 (width, height)")
        for name in ("D1", "D2"):
            if values[name].size not in (4, 5, 8, 12, 14):
                raise InputError(
                    f"calibration {path}: '{name}' has {values[name].size} coefficients "
                    "(OpenCV takes 4, 5, 8, 12 or 14)"
                )
        if any(not np.isfinite(v).all() for v in values.values()):
            raise InputError(f"calibration {path}: contains NaN or infinity")
        if abs(np.linalg.det(values["R"]) - 1.0) > 1e-3:
            raise InputError(
                f"calibration {path}: 'R' is not a rotation (determinant {np.linalg.det(values['R']):.4f})"
            )
        width, height = (int(v) for v in values["image_size"].ravel())
        return cls(
            values["K1"].astype(np.float64),
            values["D1"].ravel().astype(np.float64),
            values["K2"].astype(np.float64),
            values["D2"].ravel().astype(np.float64),
            values["R"].astype(np.float64),
            values["T"].ravel().astype(np.float64),
            (width, height),
            rms,
        )

    def undistort(self, points: np.ndarray, view: int) -> np.ndarray:
        """(n, 2) pixels of ``view`` (0 left, 1 right) with lens distortion removed (same camera matrix)."""
        k, d = (self.K1, self.D1) if view == 0 else (self.K2, self.D2)
        if not np.any(d):
            return np.asarray(points, np.float64)
        pts = np.asarray(points, np.float64).reshape(-1, 1, 2)
        return cv2.undistortPoints(pts, k, d, P=k).reshape(-1, 2)
