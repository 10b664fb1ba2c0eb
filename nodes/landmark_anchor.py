"""LandmarkAnchor: an independent landmark estimate on every frame, to bound the tracker's drift.

Tracking alone (LK + particle filter + LM) accumulates its errors over a clip;
on real video it leaves the face. This node fits the Active Shape Model on
every ``every``-th frame, started from the frontal mean shape posed by the
similarity onto this frame's LK points
(:func:`nodeflow_capture.asm.track.fit_tracked`): an estimate that does not
drift, since each frame's search starts afresh and only the pose is carried
over. ``start: previous`` poses it on the previous fit instead, independent
of the tracker; but a fit that is off — on a turned face the fit of a
frontal model is — starts the next one off too (3D head-turn clip: visible
vertices 0.85 px median, 10.8 px p95 against 0.38 / 4.9 posed on the LK
points; the real clips within 0.1 % NME). The mesh
tracker takes it as a soft constraint on the feature vertices; the tracking
monitor compares it with the tracked mesh. Every ``check_every``-th frame a
face detection near it (a cascade on that region only) checks the chain,
which restarts from the detection's fit when the two disagree and the
detection's fit matches the landmarks' patches better.

``variant: none`` emits nothing: the paper's pure tracking (for ablations).
On a frame with ``init`` points (a detection, or a file's points) the anchor
is those points. With ``debias`` the fit is made there too and its offset
from the points kept: later anchors are the fit plus that offset, so where
the init points define the convention (exact ground truth of a synthetic
clip, a user's corrected points) a fit that places this face's landmarks
differently does not pull the tracker away from them; the offset moves with
the face (the affine motion of the fit since the init frame). Without it (the
default, as with ASM detections) the fit also corrects a start that is off.

YAML::

    anchor:
      type: LandmarkAnchor
      inputs: {frame: inputs.frame, points: lk.points, init: inputs.init}
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.fit import fit_asm, start_shape
from nodeflow_capture.asm.model_file import DEFAULT_MODEL, ASMModel
from nodeflow_capture.asm.track import fit_tracked
from nodeflow_capture.geometry import median_distance, rms_radius
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import CONFIDENCE, FRAME, POINTS, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.cache import file_token
from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output, Value

JAW68 = slice(0, 17)
"""The jaw line of the iBUG 68 landmarks: the fit's contour."""


class LandmarkAnchor(Node):
    """Per-frame ASM landmarks started from the tracked pose: the anchor that bounds drift."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        variant: Literal["asm", "none"] = Field("asm", description="ASM fit from the tracked pose, or none "
                                                "(the paper's pure tracking)")
        model: str | None = Field(None, description="ASM model file (.npz; default: the shipped model)")
        markup: str = Field("capture44", description="markup of the tracked points")
        every: int = Field(1, ge=1, description="fit on every n-th frame")
        start: Literal["previous", "tracked"] = Field("tracked", description="pose the search on this "
                                                      "frame's tracked points or on the previous fit "
                                                      "(independent of the tracker, but a turned face's "
                                                      "fit errors carry over)")
        check_every: int = Field(15, ge=0, description="every n-th frame, detect the face near the anchor "
                                 "and restart the chain from the detection's fit when they disagree and "
                                 "it matches better (0: never)")
        contour: str = Field("jaw", description="markup group of the contour points (on a turned face a "
                             "landmark model puts them on the silhouette, not on the surface)")
        contour_confidence: float = Field(0.3, ge=0, le=1, description="confidence of the contour points "
                                          "on a frontal face (it falls as the head turns)")
        turn_scale: float = Field(0.08, gt=0, description="head turn at which the contour points' "
                                  "confidence halves: nose-tip offset from the eye-corner midpoint along "
                                  "the eye line, share of the eye-corner distance (about 8 degrees)")
        max_gap: float = Field(0.08, gt=0, description="disagreement that restarts the chain: median point "
                               "distance, share of the points' RMS radius")
        debias: bool = Field(False, description="keep the offset between the init points and the fit on "
                             "their frame (when the init points are the convention: ground truth, a "
                             "user's corrected points); off, the fit corrects a wrong start")

    frame = Input(FRAME, description="this frame")
    points = Input(POINTS, optional=True, description="tracked feature points this frame (LK), px")
    init = Input(POINTS, optional=True, description="points of a detection (first frame, re-detection)")
    anchor = Output(POINTS, description="the landmark estimate, feature points in markup order, px")
    confidence = Output(CONFIDENCE, description="per point, 0..1: how far to trust it (contour points "
                        "less as the head turns; points the fit finds covered hardly at all)")
    score = Output(Value(float), description="fit score: patch Mahalanobis distance per value (~1 on a "
                   "face; large off one); 0 for init points")
    point_scores = Output(CONFIDENCE, description="the same per point (H,): high where a point's patch "
                          "does not look like its landmark (covered, or the fit off it); 0 for init points")
    fit68 = Output(Array((68, 2), "float32"), description="the fit's 68 iBUG landmarks, px (the anchor is "
                   "their selection; not debiased); none on init frames")
    fit68_confidence = Output(CONFIDENCE, description="per landmark (68,), 0..1: the jaw (0-16) as the "
                              "contour points, covered landmarks hardly at all")
    ms = Output(Value(float), description="time taken by the fit, ms")

    def open(self) -> None:
        markup = load_markup(self.params.markup)
        self._selection = markup.select(np.eye(68), np.float64)
        entries = markup.entries
        self._turn_points = [entries.index(30), entries.index(36), entries.index(45)]
        self._contour = np.array([g == self.params.contour for g in markup.group_of_points()])
        self._model = ASMModel.load(self.params.model) if self.params.variant == "asm" else None
        self._detector = FaceDetector() if self._model is not None and self.params.check_every else None
        self.reset()

    def cache_token(self) -> str:
        """The model file (the code is in the cache key already)."""
        return json.dumps(file_token(Path(self.params.model) if self.params.model else DEFAULT_MODEL))

    def reset(self) -> None:
        self._count = 0
        self._offset: np.ndarray | None = None
        self._fit0: np.ndarray | None = None
        self._previous: np.ndarray | None = None

    def _confidence(self, contour: float) -> np.ndarray:
        """(H,) float32: 1, and ``contour`` for the contour points (:meth:`_contour_confidence`:
        ``contour_confidence / (1 + (turn / turn_scale)⁴)``).

        ``turn`` is the nose tip's offset from the middle of the outer eye
        corners along the eye line, over their distance, measured on
        ``points`` (the tracked ones) and on the ``fit`` (H, 2), when given,
        the larger of the two: about 0 for a frontal face and 0.3 at a
        30° head turn, where the contour points of a landmark fit lie on the
        silhouette and no longer on the skin the mesh vertices follow. Even on
        a frontal face a landmark model's contour is its least certain part
        (there is no feature along the jaw, only an edge): with confidence 1
        the 3D head-turn clip's visible vertices were 0.41 / 5.1 px (median /
        p95), 0.38 / 4.0 with 0.3, and carphone 4.02 / 4.00 % NME. The
        contour slides along the silhouette as soon as the head turns: with
        ``turn_scale`` 0.08 (halved at about 8°, was 0.15) the head-turn clip's
        visible vertices were 0.34 / 2.7 px when it changed (0.38 / 4.0), the moving light's
        0.43 / 3.2 (0.48 / 4.7); on carphone the 29 inner points stay at
        2.86 % NME (2.87) and the 15 jaw points move to 6.64 % (6.43) — the
        trackers' jaw is the outline, the mesh's the skin. Either measure
        alone can miss a turn: a hand over the nose drags its LK point
        towards the middle (the 3D hand clip, 27° turned as the hand reaches
        the mouth: about 0.05 on the LK points, 0.24 on the fit; the contour's
        confidence jumped from 0.01 to 0.26 while its fit was 11–32 px off,
        and the mesh's jaw followed it), and a fit under an occluder keeps a
        frontal proportion. Measured on both: the hand clip's visible vertices
        0.37 / 3.86 → 0.35 / 3.48 px, its covered vertices 10 frames after it
        0.44 / 1.77 → 0.29 / 1.42, the head turn's 1.41 → 1.34 p95.
        """
        out = np.ones(len(self._selection), np.float32)
        out[self._contour] = contour
        return out

    def _contour_confidence(self, points: np.ndarray, fit: np.ndarray | None = None) -> float:
        """The contour points' confidence of :meth:`_confidence`."""
        turn = max(abs(self._turn(p)) for p in ([points] if fit is None else [points, fit]))
        return self.params.contour_confidence / (1.0 + (turn / self.params.turn_scale) ** 4)

    def _turn(self, points: np.ndarray) -> float:
        """The nose tip's offset along the eye line over the outer eye corners' distance (H, 2) → float."""
        nose, left, right = points[self._turn_points]
        axis = right - left
        iod = max(float(np.linalg.norm(axis)), 1e-9)
        return float((nose - 0.5 * (left + right)) @ axis) / iod**2

    def _debiased(self, fit: np.ndarray) -> np.ndarray:
        """(H, 2) a fit plus the init frame's offset, carried by the affine motion of the fit since then.

        The offset is the fit's bias on this face; it turns, scales and
        foreshortens with the face (a yaw squeezes it), so it is moved by the
        least-squares affine map from the init frame's fit to this one.
        """
        if self._offset is None:
            return fit
        design = np.c_[self._fit0, np.ones(len(fit))]
        coef, *_ = np.linalg.lstsq(design, fit, rcond=None)
        return fit + self._offset @ coef[:2]

    def _detection_fit(self, frame: Frame, anchor: np.ndarray, score: float):
        """(fit, anchor) of a face detected near ``anchor`` when it disagrees with it and its fit
        matches the landmarks' patches better than the tracked fit's ``score``, else None.

        The check is there for a chain that has left the face, where the
        tracked fit's patches do not look like landmarks; a hand or a profile
        near the face can fool the cascade too, and the fit from such a box is
        both far off and worse (the 3D hand clip: 1.25 against 1.13 for the
        tracked fit, 1.6 RMS radii away, at the frame the hand reaches the
        chin; restarted there, the chain was lost).
        """
        found = self._detector.frontal_near(frame.gray_u8, anchor)
        if not found:
            return None
        fit = fit_asm(self._model, frame.gray_u8, start_shape(self._model, found[0]))
        points = self._debiased(self._selection @ fit.points)
        gap = median_distance(points, anchor)
        return (fit, points) if gap > self.params.max_gap * rms_radius(anchor) and fit.score < score else None

    def process(self, timestamp: int, frame: Frame, points: np.ndarray | None = None,
                init: np.ndarray | None = None) -> dict[str, Any] | None:
        if self._model is None:
            return None
        t0 = time.perf_counter()
        if init is not None:
            self._count = 0
            self._offset = None
            self._previous = np.asarray(init, np.float64)
            if self.params.debias:
                fit = fit_tracked(self._model, frame.gray_u8, init, self._selection)
                self._fit0 = self._selection @ fit.points
                self._offset = np.asarray(init, np.float64) - self._fit0
            return {"anchor": np.asarray(init, np.float32), "score": 0.0,
                    "point_scores": np.zeros(len(init), np.float32),
                    "confidence": self._confidence(self._contour_confidence(np.asarray(init, np.float64))),
                    "ms": 1000 * (time.perf_counter() - t0)}
        self._count += 1
        if points is None or self._count % self.params.every:
            return None
        pose_on = points if self.params.start == "tracked" or self._previous is None else self._previous
        fit = fit_tracked(self._model, frame.gray_u8, pose_on, self._selection)
        anchor = self._debiased(self._selection @ fit.points)
        if self._detector is not None and self._count % self.params.check_every == 0:
            checked = self._detection_fit(frame, anchor, fit.score)
            if checked is not None:
                fit, anchor = checked
        self._previous = anchor
        contour = self._contour_confidence(np.asarray(points, np.float64), anchor)
        confidence = self._confidence(contour)
        confidence68 = np.ones(len(fit.points), np.float32)
        confidence68[JAW68] = contour
        if fit.covered is not None:
            confidence *= (1 - self._selection @ fit.covered).astype(np.float32)
            confidence68 *= (1 - fit.covered).astype(np.float32)
        return {"anchor": anchor.astype(np.float32), "score": float(fit.score),
                "point_scores": (self._selection @ fit.point_scores).astype(np.float32),
                "confidence": confidence, "fit68": fit.points.astype(np.float32),
                "fit68_confidence": confidence68, "ms": 1000 * (time.perf_counter() - t0)}
