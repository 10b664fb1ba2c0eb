"""The face at the model's scale: a square crop around a shape, resized so the shape has the
reference radius, and its Gaussian pyramid. Training and fitting both look at faces this way,
so the profile models see the same scale they were trained at.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from nodeflow_capture.asm.shape_model import Similarity
from nodeflow_capture.geometry import rms_radius


@dataclass(frozen=True)
class FaceFrame:
    """A face crop and its pyramid.

    Attributes
    ----------
    levels : list of (H, W) float32
        ``levels[l]`` is the crop downsampled by 2**l.
    affine : (2, 3) float
        Image pixels → crop pixels (level 0).
    """

    levels: list
    affine: np.ndarray

    def to_crop(self, points: np.ndarray) -> np.ndarray:
        return points @ self.affine[:, :2].T + self.affine[:, 2]

    def to_image(self, points: np.ndarray) -> np.ndarray:
        inv = cv2.invertAffineTransform(self.affine)
        return points @ inv[:, :2].T + inv[:, 2]

    def pose_to_crop(self, pose: Similarity) -> Similarity:
        """An image-frame pose in crop pixels (the crop is a scale and a shift of the image)."""
        scale = float(self.affine[0, 0])
        return Similarity(scale * pose.scale, pose.angle, scale * np.asarray(pose.shift) + self.affine[:, 2])


def face_frame(gray: np.ndarray, shape: np.ndarray, reference_radius: float, side_radii: float,
               n_levels: int) -> FaceFrame:
    """Crop (H, W) ``gray`` around ``shape`` (N, 2, px) at the model scale.

    Parameters
    ----------
    reference_radius : float
        RMS radius the shape is scaled to, px.
    side_radii : float
        Crop side in reference radii.
    n_levels : int
        Pyramid levels.
    """
    scale = reference_radius / max(rms_radius(shape), 1e-6)
    image, factor = gray, 1.0
    while scale * factor < 0.5 and min(image.shape) > 32:
        image = cv2.pyrDown(image)
        factor *= 2.0
    side = round(side_radii * reference_radius / 2 ** (n_levels - 1)) * 2 ** (n_levels - 1)
    centre = shape.mean(axis=0)
    affine = np.array([[scale, 0.0, side / 2 - scale * centre[0]],
                       [0.0, scale, side / 2 - scale * centre[1]]])
    from_reduced = affine * [[factor, factor, 1.0]]
    crop = cv2.warpAffine(np.ascontiguousarray(image), from_reduced, (side, side), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    levels = [crop]
    for _ in range(n_levels - 1):
        levels.append(cv2.pyrDown(levels[-1]))
    return FaceFrame(levels, affine)
