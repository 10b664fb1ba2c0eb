"""A hand-like occluder for synthetic clips: a textured, shaded palm with fingers that crosses the face.

It enters from the side, rests over the mouth, moves up over a cheek and
leaves, rigidly and with a texture of its own — what drags a photometric
tracker — while the face's ground truth stays exact. :meth:`HandOccluder.mask`
gives the covered pixels of a frame.
"""

from __future__ import annotations

import cv2
import numpy as np


class HandOccluder:
    """A hand sprite and its path over a face.

    Parameters
    ----------
    landmarks : ndarray, (68, 2)
        The face's first-frame iBUG landmarks, px (the path is laid out on them).
    frames : int
        Clip length; the hand is in view from 25 % to 80 % of it.
    seed : int
        Texture seed.
    """

    def __init__(self, landmarks: np.ndarray, frames: int, seed: int = 0):
        lm = np.asarray(landmarks, np.float64)
        face = float(np.ptp(lm[:, 1]))
        self.frames = frames
        mouth, cheek = lm[48:68].mean(axis=0), lm[[3, 4, 31, 48]].mean(axis=0)
        outside = np.array([lm[:, 0].max() + 0.9 * face, mouth[1]])
        self.path = np.array([outside, mouth, mouth, cheek, cheek, cheek + [-1.4 * face, 0.5 * face]])
        self.path_t = frames * np.array([0.25, 0.38, 0.5, 0.6, 0.68, 0.8])
        self.sprite, self.alpha = self._draw(round(0.9 * face), np.random.default_rng(seed))

    @staticmethod
    def _draw(size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A (S, S, 3) float32 BGR hand and its (S, S) float32 alpha, palm below, fingers up."""
        s = max(size, 16)
        alpha = np.zeros((s, s), np.uint8)
        c = s // 2
        cv2.ellipse(alpha, (c, int(0.68 * s)), (int(0.3 * s), int(0.27 * s)), 0, 0, 360, 255, -1)
        for k, dx in enumerate((-0.21, -0.07, 0.07, 0.21)):
            top = int((0.08 + 0.05 * abs(k - 1.5)) * s)
            cv2.line(alpha, (int(c + dx * s), int(0.55 * s)), (int(c + dx * s * 1.15), top), 255,
                     int(0.12 * s), cv2.LINE_AA)
        alpha = cv2.GaussianBlur(alpha, (0, 0), 1.0).astype(np.float32) / 255
        shade = np.linspace(0.8, 1.1, s, dtype=np.float32)[:, None] * np.ones((1, s), np.float32)
        texture = cv2.GaussianBlur(rng.normal(0, 1, (s, s)).astype(np.float32), (0, 0), 2.0)
        texture *= 14.0 / max(float(texture.std()), 1e-6)
        base = np.array([110.0, 140.0, 195.0], np.float32)
        sprite = base[None, None] * shade[..., None] + texture[..., None]
        return sprite, alpha

    def centre(self, t: int) -> np.ndarray | None:
        """(2,) the hand's centre in frame ``t``, px; None when it is out of view."""
        if t < self.path_t[0] or t > self.path_t[-1]:
            return None
        return np.array([np.interp(t, self.path_t, self.path[:, k]) for k in range(2)])

    def _placed(self, t: int, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray] | None:
        centre = self.centre(t)
        if centre is None:
            return None
        s = len(self.alpha)
        shift = np.float32([[1, 0, centre[0] - s / 2], [0, 1, centre[1] - s / 2]])
        h, w = shape
        alpha = cv2.warpAffine(self.alpha, shift, (w, h), flags=cv2.INTER_LINEAR)
        sprite = cv2.warpAffine(self.sprite, shift, (w, h), flags=cv2.INTER_LINEAR)
        return sprite, alpha

    def draw(self, image: np.ndarray, t: int) -> np.ndarray:
        """``image`` (H, W, 3) float32 with the hand composited over it in frame ``t``."""
        placed = self._placed(t, image.shape[:2])
        if placed is None:
            return image
        sprite, alpha = placed
        return image * (1 - alpha[..., None]) + sprite * alpha[..., None]

    def mask(self, t: int, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) bool: the pixels the hand covers (alpha above one half) in frame ``t``."""
        placed = self._placed(t, shape)
        return np.zeros(shape, bool) if placed is None else placed[1] > 0.5
