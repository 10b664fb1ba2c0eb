"""Scoring a capture on a real clip against other trackers' landmarks (no ground truth there).

A reference file holds, per frame, the 68 iBUG landmarks of two independent
trackers (``dlib_landmarks`` and ``mediapipe_landmarks`` (T, 68, 2) px, with
``dlib_found`` / ``mediapipe_found`` (T,) bool). The capture's feature points
are compared with the trackers' mean (or the one that found the face) through
the markup's selection of the 68 landmarks; the error of a frame is the mean
point distance over the distance between the outer eye corners (iBUG 36 and
45), its NME. The trackers' own NME against each other sets the scale: a
capture that stays on the face agrees with their mean about as well as they
agree with each other.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.markup import Markup

TRACKERS = ("dlib", "mediapipe")


class ReferenceFileError(InputError):
    """A reference file that cannot be read or does not fit the capture."""


@dataclass(frozen=True)
class Reference:
    """Two trackers' landmarks on a clip.

    Attributes
    ----------
    landmarks : ndarray, (2, T, 68, 2) float64
        Per tracker, NaN where it found no face, px.
    """

    landmarks: np.ndarray

    @property
    def frames(self) -> int:
        return self.landmarks.shape[1]

    def mean(self) -> np.ndarray:
        """(T, 68, 2) the trackers' mean where both found the face, the one that did otherwise (NaN: none)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # frames neither tracker found: NaN
            return np.nanmean(self.landmarks, axis=0)


def load_reference(path: str | Path) -> Reference:
    """Read a reference ``.npz`` (see the module docstring)."""
    try:
        data = np.load(path)
    except (OSError, ValueError) as exc:
        raise ReferenceFileError(f"{path}: not a readable .npz file ({exc})") from exc
    marks = []
    for name in TRACKERS:
        if f"{name}_landmarks" not in data:
            raise ReferenceFileError(f"{path}: no '{name}_landmarks' array (has {', '.join(data.files)})")
        lm = np.asarray(data[f"{name}_landmarks"], np.float64).copy()
        if lm.ndim != 3 or lm.shape[1:] != (68, 2):
            raise ReferenceFileError(f"{path}: '{name}_landmarks' has shape {lm.shape}, expected (T, 68, 2)")
        found = np.asarray(data[f"{name}_found"], bool) if f"{name}_found" in data else np.ones(len(lm), bool)
        lm[~found] = np.nan
        marks.append(lm)
    if marks[0].shape != marks[1].shape:
        raise ReferenceFileError(f"{path}: the trackers cover {len(marks[0])} and {len(marks[1])} frames")
    return Reference(np.stack(marks))


def nme(points: np.ndarray, landmarks: np.ndarray, markup: Markup) -> np.ndarray:
    """(T,) NME of (T, H, 2) markup points against (T, 68, 2) landmarks (NaN where either is missing)."""
    selection = markup.select(np.eye(68), np.float64)
    target = np.einsum("hk,tkd->thd", selection, landmarks)
    iod = np.linalg.norm(landmarks[:, 36] - landmarks[:, 45], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.linalg.norm(points - target, axis=2).mean(axis=1) / iod


@dataclass(frozen=True)
class ReferenceScore:
    """Per-frame scores of a capture against a reference.

    Attributes
    ----------
    capture : ndarray, (T,) float64
        NME of the capture's valid frames against the trackers' mean (NaN on
        invalid frames and where neither tracker found the face).
    trackers : ndarray, (T,) float64
        NME of one tracker against the other (NaN unless both found the face).
    valid : ndarray, (T,) bool
        The capture's own validity.
    face : ndarray, (T,) bool
        Whether at least one tracker found a face.
    """

    capture: np.ndarray
    trackers: np.ndarray
    valid: np.ndarray
    face: np.ndarray

    def summary(self) -> dict:
        """Medians, p95, means and counts (NaN-free: ``None`` where undefined), as JSON-ready numbers."""
        def stat(x: np.ndarray, fn) -> float | None:
            x = x[np.isfinite(x)]
            return round(float(fn(x)), 5) if len(x) else None

        c, t = self.capture, self.trackers
        return {
            "frames": len(c), "valid_frames": int(self.valid.sum()),
            "face_frames": int(self.face.sum()),
            "missed_face_frames": int((self.face & ~self.valid).sum()),
            "valid_without_face": int((~self.face & self.valid).sum()),
            "nme_mean": stat(c, np.mean), "nme_median": stat(c, np.median),
            "nme_p95": stat(c, lambda x: np.percentile(x, 95)), "nme_max": stat(c, np.max),
            "trackers_nme_mean": stat(t, np.mean), "trackers_nme_median": stat(t, np.median),
        }


def score_capture(points: np.ndarray, valid: np.ndarray, reference: Reference,
                  markup: Markup) -> ReferenceScore:
    """Score (T, H, 2) capture feature points (NaN on invalid frames) with ``valid`` (T,) bool."""
    points = np.asarray(points, np.float64)
    if len(points) != reference.frames:
        raise ReferenceFileError(f"the capture has {len(points)} frames, the reference {reference.frames}")
    if points.shape[1] != markup.size:
        raise ReferenceFileError(f"the capture has {points.shape[1]} feature points, markup "
                             f"'{markup.name}' {markup.size}")
    valid = np.asarray(valid, bool)
    mean = reference.mean()
    capture = nme(points, mean, markup)
    capture[~valid] = np.nan
    a, b = reference.landmarks
    trackers = nme(np.einsum("hk,tkd->thd", markup.select(np.eye(68), np.float64), a), b, markup)
    return ReferenceScore(capture, trackers, valid, np.isfinite(mean).all(axis=(1, 2)))


def per_frame_json(values: np.ndarray) -> list:
    """(T,) values as a JSON-ready list, ``None`` where undefined (JSON has no NaN)."""
    return [None if not np.isfinite(v) else round(float(v), 5) for v in values]


def percent(value: float | None) -> str:
    """A summary NME as text: ``3.49 %``, or ``n/a`` when undefined."""
    return "n/a" if value is None else f"{100 * value:.2f} %"


def score_landmarks68(points: np.ndarray, valid: np.ndarray, reference: Reference) -> ReferenceScore:
    """Score (T, 68, 2) landmarks (NaN where not carried) against the reference, all 68 points.

    A frame's NME is the mean over the landmarks it has (NaN: none), by the
    outer-eye-corner distance of the trackers' mean.
    """
    points = np.asarray(points, np.float64)
    if points.shape[1:] != (68, 2) or len(points) != reference.frames:
        raise ReferenceFileError(f"the landmarks are {points.shape}, the reference has {reference.frames} "
                                 "frames of 68 points")
    mean = reference.mean()
    iod = np.linalg.norm(mean[:, 36] - mean[:, 45], axis=1)
    a, b = reference.landmarks
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        capture = np.nanmean(np.linalg.norm(points - mean, axis=2), axis=1) / iod
        trackers = np.linalg.norm(a - b, axis=2).mean(axis=1) / np.linalg.norm(a[:, 36] - a[:, 45], axis=1)
    valid = np.asarray(valid, bool)
    capture[~valid] = np.nan
    return ReferenceScore(capture, trackers, valid, np.isfinite(mean).all(axis=(1, 2)))
