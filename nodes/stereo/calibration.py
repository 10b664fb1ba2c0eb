"""A calibrated stereo rig, read and written as OpenCV FileStorage YAML.

The file holds ``K1, D1, K2, D2`` (intrinsics and distortion of the left and
right cameras), ``R, T`` (the right camera's pose: x_right = R x_left + T, in
mm), ``image_size`` (width, height), ``rms`` (the stereo calibration's RMS
reprojection error, px) and, where rectified, ``R1, R2, P1, P2, Q``. Points in
3D are in the left camera frame, mm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.errors import InputError


@dataclass(frozen=True)
class StereoCalibration:
    """Intrinsics, distortion and relative pose of two cameras.

    Attributes
    ----------
    K1, K2 : (3, 3) float64, px
    D1, D2 : (k,) float64 — OpenCV distortion coefficients (k = 4, 5, 8, 12 or 14)
    R : (3, 3) float64
    T : (3,) float64, mm
    image_size : (int, int) or None — width, height, px; None when the file gave none
        (taken from the first frame, :meth:`sized`)
    rms : float — RMS reprojection error of the calibration, px (NaN when not calibrated)
    """

    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    image_size: tuple[int, int] | None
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
        if self.image_size is None:
            raise InputError("the calibration gives no image size; rectification needs one")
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
        """Read a stereo calibration as :meth:`save`, ``nodeflow calibrate`` or plain OpenCV write it.

        Accepted: ``K1, D1, K2, D2`` or OpenCV's stereo sample naming ``M1, D1,
        M2, D2`` (also ``cameraMatrix1``, ``distCoeffs1``, ...); ``R, T`` in the
        same file or, as the sample writes them, in ``extrinsics.yml`` beside
        an ``intrinsics.yml``; the image size as a matrix or a sequence
        (``image_size``, ``imageSize``), as ``image_width``/``image_height``,
        or absent (then taken from the first frame, see :meth:`sized`). A
        single camera's file (``camera_matrix``) is refused with that said.

        Raises
        ------
        InputError
            Naming the file, the key and what is wrong with it.
        """
        path = Path(path)
        values = read_storage(path)
        if not ({"R", "T"} & set(values)):
            extrinsics = _extrinsics_beside(path)
            if extrinsics is not None:
                values = read_storage(extrinsics) | values
        if "camera_matrix" in values and not _pick(values, "K1"):
            raise InputError(f"calibration {path}: a single camera's calibration (camera_matrix); a stereo "
                             "rig needs K1, D1, K2, D2, R and T (or M1, D1, M2, D2 with R and T)")
        rig = {}
        for name in ("K1", "D1", "K2", "D2", "R", "T"):
            found = _pick(values, name)
            if found is None:
                where = " (nor in extrinsics.yml beside it)" if name in "RT" else ""
                raise InputError(f"calibration {path}: '{name}' is missing{where}; names read: "
                                 f"{', '.join(sorted(values)) or 'none (empty file)'}")
            key, value = found
            rig[name] = _matrix(path, key, value)
        _check_rig(path, rig)
        rms = values.get("rms")
        return cls(
            rig["K1"], rig["D1"].ravel(), rig["K2"], rig["D2"].ravel(), rig["R"], rig["T"].ravel(),
            _image_size(path, values), float(rms) if isinstance(rms, float | int) else float("nan"))

    def sized(self, size: tuple[int, int], where: str) -> StereoCalibration:
        """This calibration for frames of ``size`` (width, height): checked, or adopted when unknown."""
        if self.image_size is None:
            return replace(self, image_size=(int(size[0]), int(size[1])))
        self.check_size(size, where)
        return self

    def undistort(self, points: np.ndarray, view: int) -> np.ndarray:
        """(n, 2) pixels of ``view`` (0 left, 1 right) with lens distortion removed (same camera matrix)."""
        k, d = (self.K1, self.D1) if view == 0 else (self.K2, self.D2)
        if not np.any(d):
            return np.asarray(points, np.float64)
        pts = np.asarray(points, np.float64).reshape(-1, 1, 2)
        return cv2.undistortPoints(pts, k, d, P=k).reshape(-1, 2)


ALIASES = {
    "K1": ("K1", "M1", "cameraMatrix1", "camera_matrix_left"),
    "D1": ("D1", "dist1", "distCoeffs1", "distortion_coefficients_left"),
    "K2": ("K2", "M2", "cameraMatrix2", "camera_matrix_right"),
    "D2": ("D2", "dist2", "distCoeffs2", "distortion_coefficients_right"),
    "R": ("R",),
    "T": ("T",),
}


def read_storage(path: Path) -> dict[str, object]:
    """Top-level entries of an OpenCV FileStorage file: matrices as arrays, sequences as lists."""
    if not path.is_file():
        raise InputError(f"calibration {path}: no such file")
    if path.stat().st_size == 0:
        raise InputError(f"calibration {path}: the file is empty")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        opened = fs.isOpened()
    except (cv2.error, SystemError) as exc:
        detail = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise InputError(f"calibration {path}: not a readable OpenCV FileStorage file "
                         f"(truncated or malformed: {detail})") from None
    if not opened:
        raise InputError(f"calibration {path}: not a readable OpenCV FileStorage file")
    try:
        root = fs.root()
        names = root.keys()
        return {key: _value(root.getNode(key)) for key in names}
    finally:
        fs.release()


def _value(node: cv2.FileNode) -> object:
    if node.isMap():
        names = node.keys()
        if "data" in names and ("rows" in names or "sizes" in names):
            try:
                return node.mat()
            except cv2.error:
                return None
        return {key: _value(node.getNode(key)) for key in names}
    if node.isSeq():
        return [_value(node.at(i)) for i in range(node.size())]
    if node.isInt() or node.isReal():
        return node.real()
    if node.isString():
        return node.string()
    return None


def _pick(values: dict[str, object], name: str) -> tuple[str, object] | None:
    for key in ALIASES[name]:
        if values.get(key) is not None:
            return key, values[key]
    return None


def _matrix(path: Path, key: str, value: object) -> np.ndarray:
    try:
        array = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or array.dtype == object or array.size == 0:
        raise InputError(f"calibration {path}: '{key}' is not a matrix of numbers")
    if not np.isfinite(array).all():
        raise InputError(f"calibration {path}: '{key}' contains NaN or infinity")
    return array


def _check_rig(path: Path, rig: dict[str, np.ndarray]) -> None:
    for name in ("K1", "K2"):
        k = rig[name]
        if k.shape != (3, 3):
            raise InputError(f"calibration {path}: '{name}' is {'x'.join(map(str, k.shape))}, not 3x3")
        if k[0, 0] <= 0 or k[1, 1] <= 0 or not np.allclose(k[2], [0, 0, 1]):
            raise InputError(f"calibration {path}: '{name}' is not a camera matrix (focal lengths "
                             f"{k[0, 0]:g}, {k[1, 1]:g}; last row {k[2].tolist()}, expected [0, 0, 1])")
    if rig["R"].shape != (3, 3):
        raise InputError(f"calibration {path}: 'R' is {'x'.join(map(str, rig['R'].shape))}, not 3x3")
    if abs(np.linalg.det(rig["R"]) - 1.0) > 1e-3:
        raise InputError(f"calibration {path}: 'R' is not a rotation (determinant "
                         f"{np.linalg.det(rig['R']):.4f})")
    if rig["T"].size != 3:
        raise InputError(f"calibration {path}: 'T' has {rig['T'].size} values, not 3")
    if np.linalg.norm(rig["T"]) < 1e-9:
        raise InputError(f"calibration {path}: 'T' is zero: the two cameras cannot be at one place")
    for name in ("D1", "D2"):
        if rig[name].size not in (4, 5, 8, 12, 14):
            raise InputError(f"calibration {path}: '{name}' has {rig[name].size} coefficients "
                             "(OpenCV takes 4, 5, 8, 12 or 14)")


def _image_size(path: Path, values: dict[str, object]) -> tuple[int, int] | None:
    for key in ("image_size", "imageSize"):
        if values.get(key) is not None:
            try:
                size = np.asarray(values[key], np.float64).ravel()
            except (TypeError, ValueError):
                size = np.zeros(0)
            if size.size != 2 or not np.isfinite(size).all() or (size <= 0).any():
                raise InputError(f"calibration {path}: '{key}' must be two positive numbers "
                                 "(width, height)")
            return int(size[0]), int(size[1])
    if "image_width" in values or "image_height" in values:
        w, h = values.get("image_width"), values.get("image_height")
        if not (isinstance(w, float | int) and isinstance(h, float | int) and w > 0 and h > 0):
            raise InputError(f"calibration {path}: 'image_width' and 'image_height' must both be "
                             "positive numbers")
        return int(w), int(h)
    return None


def _extrinsics_beside(path: Path) -> Path | None:
    """OpenCV's stereo sample writes ``intrinsics.yml`` and ``extrinsics.yml`` side by side."""
    name = path.name.replace("intrinsics", "extrinsics")
    candidates = [path.with_name(name)] if name != path.name else []
    candidates += [path.with_name(f"extrinsics{suffix}") for suffix in (".yml", ".yaml", ".xml")]
    return next((c for c in candidates if c != path and c.is_file()), None)
