"""The synthetic stereo rig: a textured 3D face with known expression and head motion, seen by two cameras.

The face is a mesh in model coordinates (mm; x right, y up, z toward the
viewer) with expression blendshapes: the generated stylised head with three
procedural ones (jaw open, smile, brow raise), or the Surrey Face Model with
its six. A face photo (scikit-image's astronaut by default) is mapped onto it
through the 68 landmarks (an RBF from the model's landmark positions to the
photo's), so the surface has real skin texture to track. Each frame the
expression weights and the head pose change smoothly; the two cameras (same
intrinsics, the right one ``baseline`` mm to the right) photograph it with
:mod:`nodeflow_capture.stereo.render`, in front of a textured background plane, with
different gains, a slow exposure drift and noise. The true 3D position of
every surface point, every frame, is known exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
import triangle
from nodeflow_capture.capture.raster import barycentric
from nodeflow_capture.errors import InputError
from nodeflow_capture.geometry import project
from nodeflow_capture.retarget.head3d import stylised_head
from nodeflow_capture.retarget.rbf import MultiquadricRBF
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.stereo.render import Fragments, perspective_weights, rasterise, shade
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial.transform import Rotation


class SceneParams(BaseModel):
    """What every synthetic 3D-face clip is set by: the face, the camera, the clip (node params base)."""

    model_config = ConfigDict(extra="forbid")
    model: str = Field("default", description="'default' (stylised head) or a Surrey Face Model .npz")
    image: str = Field("astronaut", description="face photo for the texture ('astronaut' or a path)")
    landmarks: str | None = Field(None, description="the photo's iBUG-68 landmarks (default: beside it)")
    frames: int = Field(120, ge=1, description="clip length, frames")
    width: int = Field(640, ge=64, description="frame width, px")
    height: int = Field(480, ge=64, description="frame height, px")
    focal: float = Field(800.0, gt=0, description="focal length, px")
    distance: float = Field(600.0, gt=100, description="camera to face centre, mm")
    fps: float = Field(30.0, gt=0, description="frame rate, frames/s")
    expression: float = Field(1.0, ge=0, description="expression amplitude multiplier")
    head_mm: float = Field(8.0, ge=0, description="head translation amplitude, mm")
    noise: float = Field(1.0, ge=0, description="Gaussian noise sigma, gray levels")
    seed: int = Field(0, description="noise seed")


@dataclass(frozen=True)
class FaceModel:
    """A textured face with blendshapes.

    Attributes
    ----------
    rest : (N, 3) float64, mm, model coordinates
    triangles : (F, 3) int64, outward normals toward +z
    blendshapes : (B, N, 3) float64, mm — offsets at weight 1
    names : tuple of str — blendshape names
    landmark_vertex : (68,) int64 — the vertex of each iBUG landmark
    uv : (N, 2) float32 — texture coordinates, px of ``texture``
    texture : (H, W, 3) float32 BGR
    """

    rest: np.ndarray
    triangles: np.ndarray
    blendshapes: np.ndarray
    names: tuple
    landmark_vertex: np.ndarray
    uv: np.ndarray
    texture: np.ndarray


def _gauss(xy: np.ndarray, centre: np.ndarray, sigma: tuple[float, float]) -> np.ndarray:
    return np.exp(-0.5 * np.sum(((xy - centre) / np.asarray(sigma)) ** 2, axis=1))


def procedural_blendshapes(rest: np.ndarray, marks: np.ndarray) -> tuple[np.ndarray, tuple]:
    """(3, N, 3) jaw-open, smile and brow-raise offsets (mm) for a face with landmarks ``marks`` (68, 3)."""
    xy = rest[:, :2]
    upper_lip, chin_y = marks[[50, 51, 52]].mean(axis=0)[1], marks[8, 1]
    below = np.clip((upper_lip - xy[:, 1]) / max(upper_lip - chin_y, 1.0), 0.0, 1.0)
    weight = below * below * (3 - 2 * below) * np.exp(-0.5 * (xy[:, 0] / 45.0) ** 2)
    jaw = np.zeros_like(rest)
    jaw[:, 1], jaw[:, 2] = -8.0 * weight, -2.5 * weight
    smile = np.zeros_like(rest)
    for corner, side in ((marks[48], -1.0), (marks[54], 1.0)):
        g = _gauss(xy, corner[:2], (12.0, 10.0))
        smile[:, 0] += side * 4.0 * g
        smile[:, 1] += 3.5 * g
    brows = np.zeros_like(rest)
    brow_y = marks[17:27, 1].mean()
    brows[:, 1] = 4.0 * np.exp(-0.5 * ((xy[:, 1] - brow_y) / 9.0) ** 2) * (np.abs(xy[:, 0]) < 60)
    return np.stack([jaw, smile, brows]), ("jaw_open", "smile", "brow_raise")


def _texture_mapping(
    rest: np.ndarray, landmark_vertex: np.ndarray, photo_landmarks: np.ndarray
) -> np.ndarray:
    """(N, 2) photo px of every vertex: an RBF from the landmarks' model x-y to their photo positions."""
    _, first = np.unique(landmark_vertex, return_index=True)
    rbf = MultiquadricRBF.fit(rest[landmark_vertex[first], :2], photo_landmarks[first], affine=True)
    return rbf(rest[:, :2]).astype(np.float32)


def default_face(
    photo: np.ndarray, photo_landmarks: np.ndarray, vertices: int = 6000, margin_mm: float = 25.0
) -> FaceModel:
    """The stylised head reaching ``margin_mm`` beyond its jaw line, procedural blendshapes, the photo."""
    rest, triangles, ids, _ = stylised_head(vertices, margin_mm)
    shapes, names = procedural_blendshapes(rest, rest[ids])
    uv = _texture_mapping(rest, ids, photo_landmarks)
    return FaceModel(rest, triangles, shapes, names, ids, uv, photo.astype(np.float32))


def surrey_face(npz_path: str, photo: np.ndarray, photo_landmarks: np.ndarray) -> FaceModel:
    """The Surrey Face Model's mean face and its six expression blendshapes (``sfm_3448.npz``)."""
    try:
        data = np.load(npz_path)
        rest = data["mean_vertices"].astype(np.float64)
        triangles = data["triangles"].astype(np.int64)
        shapes = data["blendshapes"].astype(np.float64)
        names = tuple(str(n) for n in data["blendshape_names"])
        ids = data["ibug_vertex"].astype(np.int64)
        mouth = data["mouth_loop"].astype(np.int64) if "mouth_loop" in data.files else None
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{npz_path}: not a Surrey Face Model npz ({exc})") from None
    if mouth is not None:
        triangles = np.vstack([triangles, close_loop(rest, mouth)])
    uv = _texture_mapping(rest, ids, photo_landmarks)
    return FaceModel(rest, triangles, shapes, names, ids, uv, photo.astype(np.float32))


def close_loop(vertices: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """(k, 3) triangles closing the hole bounded by a vertex loop (the SFM's open mouth), facing +z.

    A camera would otherwise see the wall through the mouth, which no face
    shows; the cap carries the photo's lips and teeth and stretches with them.
    """
    outline = vertices[loop, :2]
    segments = np.column_stack([np.arange(len(loop)), np.roll(np.arange(len(loop)), -1)])
    cap = triangle.triangulate({"vertices": outline, "segments": segments}, "pQ")
    if len(cap["vertices"]) != len(loop):
        raise InputError("the mouth loop could not be closed without new vertices")
    faces = loop[cap["triangles"]]
    corners = vertices[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    return np.where((normals[:, 2] < 0)[:, None], faces[:, ::-1], faces)


@dataclass(frozen=True)
class StereoMotion:
    """Expression weights and head pose over a clip: smooth, known, repeatable."""

    frames: int
    expression: float = 1.0
    head_deg: float = 4.0
    head_mm: float = 8.0

    def weights(self, t: int, count: int) -> np.ndarray:
        """(count,) blendshape weights at frame t, in [0, expression]."""
        phase = 2 * np.pi * t / max(self.frames, 1)
        k = np.arange(count)
        return self.expression * 0.5 * (1 - np.cos(phase * (1 + k % 3) + k * 1.3))

    def pose(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Head rotation (3, 3) about the face centre and translation (3,) mm, model axes."""
        phase = 2 * np.pi * t / max(self.frames, 1)
        angles = self.head_deg * np.array(
            [0.6 * np.sin(phase * 1.3), np.sin(phase), 0.4 * np.sin(phase * 0.7)]
        )
        shift = self.head_mm * np.array([np.sin(phase * 0.9), 0.5 * np.sin(phase * 1.1), 0.6 * np.sin(phase)])
        return Rotation.from_euler("xyz", angles, degrees=True).as_matrix(), shift


@dataclass(frozen=True)
class TurnMotion(StereoMotion):
    """Large head turns for monocular scenarios: yaw up to ``yaw_deg``, pitch up to ``pitch_deg``."""

    yaw_deg: float = 30.0
    pitch_deg: float = 15.0

    def pose(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        phase = 2 * np.pi * t / max(self.frames, 1)
        angles = np.array([self.pitch_deg * np.sin(1.5 * phase + 0.6), self.yaw_deg * np.sin(phase),
                           0.2 * self.pitch_deg * np.sin(0.7 * phase)])
        shift = self.head_mm * np.array([np.sin(phase * 0.9), 0.5 * np.sin(phase * 1.1), 0.6 * np.sin(phase)])
        return Rotation.from_euler("xyz", angles, degrees=True).as_matrix(), shift


def rig_calibration(width: int, height: int, focal: float, baseline: float) -> StereoCalibration:
    """Two identical pinhole cameras (no distortion), the right one ``baseline`` mm to the right."""
    k = np.array([[focal, 0, (width - 1) / 2], [0, focal, (height - 1) / 2], [0, 0, 1.0]])
    return StereoCalibration(
        k,
        np.zeros(5),
        k.copy(),
        np.zeros(5),
        np.eye(3),
        np.array([-baseline, 0.0, 0.0]),
        (width, height),
        0.0,
    )


def background_texture(seed: int = 7, size: int = 1400) -> np.ndarray:
    """(size, size, 3) float32: a band-limited random pattern for the wall behind the face (1 px per mm)."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 1, (size, size, 3)).astype(np.float32)
    gray = noise.mean(axis=2, keepdims=True)
    pattern = (
        cv2.GaussianBlur(gray, (0, 0), 4.0)[..., None] + 0.8 * cv2.GaussianBlur(gray, (0, 0), 20.0)[..., None]
    )
    pattern = (pattern - pattern.mean()) / pattern.std()
    return np.clip(120 + 28 * pattern * np.array([0.9, 1.0, 1.1], np.float32), 0, 255).astype(np.float32)


class StereoScene:
    """The face, its motion and the rig: camera-frame vertices, both views and the truth, per frame."""

    def __init__(
        self,
        face: FaceModel,
        motion: StereoMotion,
        calibration: StereoCalibration,
        distance: float = 600.0,
        wall: float = 1400.0,
    ):
        self.face, self.motion, self.calibration = face, motion, calibration
        self.distance, self.wall = distance, wall
        self.centre = face.rest[face.landmark_vertex].mean(axis=0)
        self.offset = np.array([calibration.baseline_mm / 2, 0.0, distance])

    def model_vertices(self, t: int) -> np.ndarray:
        """(N, 3) face vertices at frame t, model coordinates (expression and head pose applied)."""
        weights = self.motion.weights(t, len(self.face.blendshapes))
        shaped = self.face.rest + np.tensordot(weights, self.face.blendshapes, axes=1)
        rotation, shift = self.motion.pose(t)
        return (shaped - self.centre) @ rotation.T + self.centre + shift

    def camera_vertices(self, t: int) -> np.ndarray:
        """(N, 3) face vertices at frame t in the left camera frame, mm (x right, y down, z forward)."""
        m = self.model_vertices(t) - self.centre
        return np.column_stack([m[:, 0], -m[:, 1], -m[:, 2]]) + self.offset

    def to_right(self, points: np.ndarray) -> np.ndarray:
        return points @ self.calibration.R.T + self.calibration.T

    @cached_property
    def backgrounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The wall as each camera sees it, (H, W, 3) float32."""
        texture = background_texture()
        half = texture.shape[0] / 2
        plane = np.array([[1.0, 0, -half + 0.5], [0, 1.0, -half + 0.5], [0, 0, 1.0]])
        views = []
        for r, t, k in (
            (np.eye(3), np.zeros(3), self.calibration.K1),
            (self.calibration.R, self.calibration.T, self.calibration.K2),
        ):
            homography = k @ np.column_stack([r[:, 0], r[:, 1], r[:, 2] * self.wall + t]) @ plane
            views.append(
                cv2.warpPerspective(
                    texture,
                    homography,
                    self.calibration.image_size,
                    flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REFLECT,
                )
            )
        return views[0], views[1]

    def render_view(self, points: np.ndarray, k: np.ndarray,
                    wall: np.ndarray) -> tuple[np.ndarray, Fragments]:
        """One camera's image (H, W, 3) float32 of camera-frame face vertices (N, 3), and its fragments."""
        faces = self.face.triangles
        fragments = rasterise(k, points, faces, self.calibration.image_size)
        return shade(fragments, faces, self.face.uv, self.face.texture, wall), fragments

    def render(self, t: int) -> tuple[np.ndarray, np.ndarray, Fragments]:
        """Both views at frame t before gain and noise, (H, W, 3) float32, and the left view's fragments."""
        left3d = self.camera_vertices(t)
        left, fragments = self.render_view(left3d, self.calibration.K1, self.backgrounds[0])
        right, _ = self.render_view(self.to_right(left3d), self.calibration.K2, self.backgrounds[1])
        return left, right, fragments


@dataclass(frozen=True)
class StereoTruth:
    """Ground truth of one frame: where the surface points seen in the left view at frame 0 are now."""

    scene: StereoScene
    anchor: Fragments
    t: int

    def surface(self, points0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Triangles (n,) and perspective-correct weights (n, 3) of left-view frame-0 pixels (n, 2)."""
        p = np.asarray(points0, np.float64)
        w, h = self.scene.calibration.image_size
        cols = np.clip(np.rint(p[:, 0]).astype(int), 0, w - 1)
        rows = np.clip(np.rint(p[:, 1]).astype(int), 0, h - 1)
        tri = self.anchor.triangle[rows, cols].astype(np.int64)
        first = self.scene.camera_vertices(0)
        corners = first[self.scene.face.triangles[np.maximum(tri, 0)]]
        screen = barycentric(
            p, project(self.scene.calibration.K1, corners.reshape(-1, 3)).reshape(-1, 3, 2)
        )
        weights = perspective_weights(screen, corners[:, :, 2])
        weights[tri < 0] = np.nan
        return np.maximum(tri, 0), weights

    def map3d(self, points0: np.ndarray) -> np.ndarray:
        """(n, 3) left-camera-frame positions (mm) at this frame of the frame-0 left-view pixels (n, 2).

        Points that were off the face (on the background) in frame 0 have no truth: NaN.
        """
        tri, weights = self.surface(points0)
        now = self.scene.camera_vertices(self.t)
        return np.einsum("nb,nbd->nd", weights, now[self.scene.face.triangles[tri]])

    def map(self, points0: np.ndarray) -> np.ndarray:
        """(n, 2) left-view pixels at this frame (for the 2D metrics)."""
        return project(self.scene.calibration.K1, self.map3d(points0))

    def map_right(self, points0: np.ndarray) -> np.ndarray:
        """(n, 2) right-view pixels at this frame."""
        return project(self.scene.calibration.K2, self.scene.to_right(self.map3d(points0)))
