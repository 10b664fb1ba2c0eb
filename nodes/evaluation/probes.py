"""Harder copies of a real clip with reference landmarks: what users' footage has and the clips lack.

A probe moves the frames and the references' points alike — a head roll, a
zoom (the face coming towards the camera and back), both — by a similarity
about the face, so the references stay as true for the new frames as they
were for the old (their points are moved exactly, the frames resampled); or
it pastes an object across the mouth and keeps the references, which are
where the face under it is. ``benchmarks/bench_real_probes.py`` runs the
capture on them (:func:`write_probe`).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.evaluation.reference import load_reference
from nodeflow_capture.io.video import VideoFile

POINT_ARRAYS = ("dlib_landmarks", "mediapipe_landmarks", "mediapipe_mesh468")
"""The reference arrays of points, moved with the frames."""


def ramp(t: int, frames: int) -> float:
    """0 on the first and last of ``frames`` frames, 1 in the middle: ``sin(π t / (frames − 1))``."""
    return float(np.sin(np.pi * t / max(frames - 1, 1)))


def similarity_about(centre: np.ndarray, angle_deg: float, scale: float) -> np.ndarray:
    """(2, 3) affine turning image points by ``angle_deg`` (counter-clockwise on screen) and scaling by
    ``scale`` about ``centre`` (2,) px, which stays where it is."""
    return cv2.getRotationMatrix2D((float(centre[0]), float(centre[1])), float(angle_deg), float(scale))


def roll_zoom(frames: int, centre: np.ndarray, roll_deg: float, zoom: float) -> np.ndarray:
    """(T, 2, 3) per-frame similarities: the roll rising to ``roll_deg`` and the scale to ``1 + zoom``
    in the middle of the clip and both back by its end (:func:`ramp`)."""
    return np.stack([similarity_about(centre, roll_deg * ramp(t, frames), 1.0 + zoom * ramp(t, frames))
                     for t in range(frames)])


def move_points(points: np.ndarray, affine: np.ndarray) -> np.ndarray:
    """Points (..., 2) px through a (2, 3) affine; NaN stays NaN."""
    return points @ affine[:, :2].T + affine[:, 2]


def move_frame(image: np.ndarray, affine: np.ndarray) -> np.ndarray:
    """An image (H, W[, C]) resampled through a (2, 3) affine (bilinear, the border repeated)."""
    h, w = image.shape[:2]
    return cv2.warpAffine(image, affine, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def occluder_centres(mouth: np.ndarray, size: float, enter: int, hold: int, leave: int) -> np.ndarray:
    """(T, 2) px: where an object crossing the mouth is on each frame, NaN where it is not in the frame.

    It comes in from below right between frames ``enter`` and ``hold``, stays on
    the mouth (T, 2) until ``leave - (hold - enter)``, and goes out to the right by
    ``leave``; ``size`` (px, e.g. the eye-corner distance) scales its path.
    """
    out = np.full_like(np.asarray(mouth, np.float64), np.nan)
    travel = hold - enter
    for t in range(len(mouth)):
        if enter <= t < hold:
            out[t] = mouth[t] + (1 - (t - enter) / travel) * np.array([1.5, 2.0]) * size
        elif hold <= t <= leave - travel:
            out[t] = mouth[t]
        elif leave - travel < t <= leave:
            out[t] = mouth[t] + (t - leave + travel) / travel * np.array([2.5, 0.3]) * size
    return out


def paste_ellipse(image: np.ndarray, centre: np.ndarray, axes: tuple[float, float],
                  texture: np.ndarray) -> np.ndarray:
    """``image`` (H, W, 3) uint8 with an ellipse of half-axes ``axes`` (px) at ``centre`` (2,) px filled
    from ``texture`` (H, W, 3), its edge blended over about an eighth of its radius; a NaN centre
    leaves the image as it is."""
    if not np.isfinite(centre).all():
        return image
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    d = ((xx - centre[0]) / axes[0]) ** 2 + ((yy - centre[1]) / axes[1]) ** 2
    alpha = np.clip((1.0 - d) * 8.0, 0.0, 1.0)[..., None]
    return (image * (1.0 - alpha) + texture * alpha).round().astype(np.uint8)


def occluder_texture(shape: tuple[int, int], tone: np.ndarray | None, seed: int = 1) -> np.ndarray:
    """(H, W, 3) uint8: blurred noise, dark (a hand in shadow, a microphone) or, with a BGR ``tone``
    (3,), that colour ±15 % (a hand close to the skin's colour)."""
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.uniform(0, 255, (*shape, 3)).astype(np.uint8), (0, 0), 3) / 255.0
    if tone is None:
        return (76.5 * noise).astype(np.uint8)
    return np.clip(np.asarray(tone, np.float64) * (0.85 + 0.3 * noise), 0, 255).astype(np.uint8)


def read_frames(path: Path) -> tuple[list[np.ndarray], float]:
    """The BGR frames of a video and its frame rate."""
    reader = cv2.VideoCapture(str(path))
    fps = reader.get(cv2.CAP_PROP_FPS) or 30.0
    frames = []
    while True:
        ok, image = reader.read()
        if not ok:
            break
        frames.append(image)
    reader.release()
    return frames, fps


def write_probe(video: Path, reference: Path, kind: str, args: dict, out: Path) -> tuple[Path, Path]:
    """Write a probe of ``video`` and its ``reference`` (.npz, :mod:`~nodeflow_capture.evaluation.reference`)
    into the folder ``out``: (``probe.mp4``, H.264; ``probe.npz``).

    ``kind`` ``roll_zoom`` (``args``: ``roll_deg``, ``zoom``, :func:`roll_zoom` about the first
    frame's face) or ``occluder`` (``args``: ``skin``, bool: an ellipse 1.8 x 1.1 eye-corner
    distances, :func:`occluder_texture`, across the mouth from frame 10 to 55).
    """
    frames, fps = read_frames(video)
    data = np.load(reference)
    arrays = {k: data[k][:len(frames)].copy() for k in data.files}
    frames = frames[:len(arrays["dlib_landmarks"])]
    landmarks = load_reference(reference).mean()[:len(frames)]  # (T, 68, 2)
    h, w = frames[0].shape[:2]
    if kind == "roll_zoom":
        affines = roll_zoom(len(frames), landmarks[0].mean(axis=0), args["roll_deg"], args["zoom"])
        frames = [move_frame(f, a) for f, a in zip(frames, affines, strict=True)]
        for key in POINT_ARRAYS:
            if key in arrays:
                arrays[key] = np.stack([move_points(p, a) for p, a in zip(arrays[key], affines, strict=True)])
    else:
        size = float(np.linalg.norm(landmarks[0, 45] - landmarks[0, 36]))
        tone = frames[0][int(landmarks[0, 29, 1]), int(landmarks[0, 29, 0])] if args["skin"] else None
        texture = occluder_texture((h, w), tone)
        centres = occluder_centres(landmarks[:, 48:68].mean(axis=1), size, 10, 25, 55)
        frames = [paste_ellipse(f, c, (0.9 * size, 0.55 * size), texture)
                  for f, c in zip(frames, centres, strict=True)]
    movie = VideoFile(out / "probe.mp4", fps, (w, h))
    for image in frames:
        movie.write(image)
    movie.close()
    np.savez(out / "probe.npz", **arrays)
    return out / "probe.mp4", out / "probe.npz"
