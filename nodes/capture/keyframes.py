"""Keyframe references for the mesh tracker: appearance that follows the face (SPEC §2.3, ours).

A single first-frame reference stops matching when the face smiles, opens
its mouth or turns into other light; the previous frame as the reference
follows appearance but lets errors accumulate. A keyframe set keeps a few
references, each a frame with the mesh on it, taken only when that mesh is
trustworthy — it agrees with the independent landmark estimate and nothing
covers it — and when the face looks unlike every keyframe so far; each
frame is tracked against the keyframe whose shape (the feature points,
centred and scaled: expression and head roll) is closest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from nodeflow_capture.capture.photometric import Reference


def normalised_shape(points: np.ndarray) -> np.ndarray:
    """(H, 2) points centred and scaled to unit RMS radius (translation and size removed)."""
    p = np.asarray(points, np.float64)
    centred = p - p.mean(axis=0)
    return centred / max(float(np.sqrt((centred**2).sum(axis=1).mean())), 1e-9)


@dataclass
class Keyframe:
    """A reference and the normalised feature shape it was taken at."""

    reference: Reference
    shape: np.ndarray
    used: int = 0


@dataclass
class KeyframeSet:
    """Up to ``capacity`` keyframes; the first (the mesh's own frame) is never dropped.

    Parameters
    ----------
    capacity : int
        Most keyframes kept; when full, the least used one (not the first) goes.
    spacing : float
        A new keyframe must differ from every kept one by this much
        (RMS distance of the normalised shapes, a share of the face's RMS radius).
    """

    capacity: int = 6
    spacing: float = 0.04
    frames: list[Keyframe] = field(default_factory=list)

    def distances(self, points: np.ndarray) -> np.ndarray:
        """(K,) RMS distance of the normalised shape of ``points`` (H, 2) to each keyframe's."""
        shape = normalised_shape(points)
        return np.array([np.sqrt(((k.shape - shape) ** 2).sum(axis=1).mean()) for k in self.frames])

    def closest(self, points: np.ndarray) -> Reference:
        """The reference of the keyframe whose shape is closest to ``points`` (H, 2)."""
        best = self.frames[int(np.argmin(self.distances(points)))]
        best.used += 1
        return best.reference

    def offer(self, reference_maker, points: np.ndarray) -> bool:
        """Add a keyframe at ``points`` (H, 2) when it is far from all; ``reference_maker()`` builds it.

        Returns whether it was added.
        """
        if self.frames and self.distances(points).min() < self.spacing:
            return False
        if len(self.frames) >= self.capacity:
            drop = 1 + int(np.argmin([k.used for k in self.frames[1:]]))
            del self.frames[drop]
        self.frames.append(Keyframe(reference_maker(), normalised_shape(points)))
        return True
