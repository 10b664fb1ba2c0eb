"""The retargeting rig: the first-frame source mesh mapped onto a target, and per-frame expression transfer.

Built once (SPEC §4): an RBF trained on the corresponding points maps the
first-frame source mesh onto the target — the image plane of a 2D target, or
the surface of a 3D one (a monocular capture's mesh is cast along −z onto the
front of the mesh, with the image's y axis turned up; a 3D capture's mesh
goes to the closest surface points). Those are the driving points.

Per frame: the head's motion is the similarity that best maps the first-frame
stable points onto this frame's; the expression is what remains once it is
undone. The expression displacements are carried to the target — scaled by
the mean edge-length ratio (eqs. 12–13, ``edge_ratio``) or by the RBF's local
Jacobian (``local``: direction and size follow the target's local
proportions, as in Noh & Neumann's expression cloning) — and, for a 3D target
driven by a 2D capture, lifted onto the surface (kept in its tangent plane).
The head motion is returned apart, moved to the target's centre with its
translation scaled alike, so renderers apply it to the whole target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget import similarity
from nodeflow_capture.retarget.head_pose import HeadPose
from nodeflow_capture.retarget.rbf import MultiquadricRBF, displacement_scale
from nodeflow_capture.retarget.surface import (
    SurfacePoints,
    barycentric,
    closest_points,
    project_front,
    surface_normals,
)
from nodeflow_capture.retarget.targets import Target2D, Target3D
from scipy.spatial import Delaunay as ScipyDelaunay

Correspondence = Literal["features", "vertices"]
DisplacementMode = Literal["edge_ratio", "local"]
HeadMode = Literal["separate", "pose3d", "ignore", "raw"]
FLIP_Y = np.array([1.0, -1.0])
MIN_NORMAL_Z = 0.2


def piecewise_affine_correspondence(points: np.ndarray, source_features: np.ndarray,
                                    target_features: np.ndarray) -> np.ndarray:
    """(n, d_t) images of ``points`` (n, d_s) by the piecewise-affine map of the features' triangulation.

    The features are triangulated in the x-y plane (a 3D capture's front view),
    and each point keeps its barycentric weights in its triangle.
    """
    plane, features = points[:, :2], source_features[:, :2]
    tri = ScipyDelaunay(features)
    simplex = tri.find_simplex(plane, tol=1e-6)
    outside = simplex < 0
    if outside.any():
        centroids = features[tri.simplices].mean(axis=1)
        for i in np.flatnonzero(outside):
            simplex[i] = int(np.argmin(np.linalg.norm(centroids - plane[i], axis=1)))
    weights = barycentric(plane, features[tri.simplices[simplex]])
    return np.einsum("nb,nbd->nd", weights, target_features[tri.simplices[simplex]])


@dataclass(eq=False)
class Rig:
    """Everything retargeting computes once, on the first frame.

    Attributes
    ----------
    source_rest : (V, d_s) float64
        First-frame source vertices (px, y down; for a 3D target from a 2D capture, y turned up).
    rest : (V, d_t) float64
        Rest positions of the driving points on the target (target px or model units).
    triangles : (F, 3) int64
        The source mesh's triangles (the driving points share them).
    feature_index : (H,) int64
    stable : (k,) int64
        Vertices whose motion measures the head's.
    scale : float
        s_o^t of eqs. 12–13.
    rbf : MultiquadricRBF
    jacobians : (V, d_t', d_s) float64 or None
        The RBF's Jacobian at each source vertex (``local`` mode).
    surface : SurfacePoints or None
        Where the driving points lie on a 3D target.
    normals : (V, 3) float64 or None
        The target surface normals there.
    lift : bool
        Whether a 2D capture drives a 3D target.
    axes : (d_s,) float64
        Signs turning the capture's axes into the target's (image y down → up;
        a 3D capture's camera frame, y down and z forward, → y up, facing +z).
    head_mode : str
    """

    source_rest: np.ndarray
    rest: np.ndarray
    triangles: np.ndarray
    feature_index: np.ndarray
    stable: np.ndarray
    scale: float
    rbf: MultiquadricRBF
    jacobians: np.ndarray | None
    surface: SurfacePoints | None
    normals: np.ndarray | None
    lift: bool
    head_mode: str
    axes: np.ndarray
    pose: HeadPose | None = None

    @property
    def dims(self) -> int:
        return self.rest.shape[1]

    def _source(self, vertices: np.ndarray) -> np.ndarray:
        v = np.asarray(vertices, np.float64)
        if v.shape != self.source_rest.shape:
            raise InputError(f"retarget: {v.shape} source vertices, but the first frame had "
                            f"{self.source_rest.shape}")
        return v * self.axes

    def transfer(self, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Driving-point positions (V, d_t) for this frame's source vertices, and the head motion.

        Returns
        -------
        points : (V, d_t) float64
            Rest positions moved by the retargeted expression, in the target's (head) frame.
        head : (d_t + 1, d_t + 1) float64
            The head's similarity in target space (identity unless ``head_mode`` is ``separate``).
        """
        v = self._source(vertices)
        head = np.eye(self.dims + 1)
        if self.head_mode == "raw":
            expression = v - self.source_rest
        elif self.pose is not None:
            frontal, motion = self.pose.frontal(np.asarray(vertices, np.float64))
            expression = frontal * self.axes - self.source_rest
            flip = np.diag([*self.axes, 1.0])
            head = self._target_head(flip @ motion @ flip)
        else:
            motion = similarity.fit_similarity(self.source_rest[self.stable], v[self.stable])
            expression = similarity.apply(np.linalg.inv(motion), v) - self.source_rest
            if self.head_mode == "separate":
                head = self._target_head(motion)
        if self.jacobians is not None:
            moved = np.einsum("vij,vj->vi", self.jacobians, expression)
        else:
            moved = self.scale * expression
        if self.lift:
            n = self.normals
            nz = np.where(np.abs(n[:, 2]) < MIN_NORMAL_Z, np.copysign(MIN_NORMAL_Z, n[:, 2]), n[:, 2])
            dz = -(n[:, 0] * moved[:, 0] + n[:, 1] * moved[:, 1]) / nz
            moved = np.column_stack([moved, dz])
        return self.rest + moved, head

    def _target_head(self, motion: np.ndarray) -> np.ndarray:
        centre = self.source_rest[self.stable].mean(axis=0)
        if self.lift:
            motion = similarity.lift_planar(motion)
            centre = np.append(centre, 0.0)
        return similarity.about(motion, centre, self.rest[self.stable].mean(axis=0), self.scale)


def build_rig(source_vertices: np.ndarray, triangles: np.ndarray, feature_index: np.ndarray,
              stable_features: tuple, target: Target2D | Target3D,
              correspondence: Correspondence = "features",
              affine: bool = True, displacement: DisplacementMode = "edge_ratio",
              head_mode: HeadMode = "separate", camera_frame: bool = True,
              image_size: tuple[int, int] | None = None, focal: float | None = None) -> Rig:
    """Map the first-frame source mesh (vertices (V, 2|3), triangles (F, 3)) onto ``target``.

    A 3D capture is in its left camera's frame (``camera_frame``: y down, z
    forward, as Triangulate writes it) unless said otherwise. ``head_mode``
    ``pose3d`` (monocular captures) needs the frame's ``image_size`` (width,
    height) and a ``focal`` length in px (default: the image width).
    """
    src = np.asarray(source_vertices, np.float64)
    triangles = np.asarray(triangles, np.int64)
    feature_index = np.asarray(feature_index, np.int64)
    if not np.isfinite(src).all():
        raise InputError("retarget: the first-frame source vertices contain NaN")
    if len(target.landmarks) != len(feature_index):
        raise InputError(f"retarget: the target has {len(target.landmarks)} landmarks but the capture "
                        f"tracks {len(feature_index)} feature points (use the same markup)")
    lift = target.dims == 3 and src.shape[1] == 2
    if target.dims == 2 and src.shape[1] == 3:
        raise InputError("retarget: a 3D capture cannot drive a 2D target; use a 3D target (HeadTarget)")
    if lift:
        axes = FLIP_Y
    elif src.shape[1] == 3 and camera_frame:
        axes = np.array([1.0, -1.0, -1.0])
    else:
        axes = np.ones(src.shape[1])
    src = src * axes
    goal = target.landmarks[:, :2] if lift else target.landmarks
    features = src[feature_index]
    if correspondence == "vertices":
        centres, values = src, piecewise_affine_correspondence(src, features, goal)
    else:
        centres, values = features, goal
    rbf = MultiquadricRBF.fit(centres, values, affine=affine)
    mapped = rbf(src)
    surface = normals = None
    if target.dims == 3:
        if lift:
            surface = project_front(mapped, target.vertices, target.triangles)
        else:
            surface = closest_points(mapped, target.vertices, target.triangles)
        rest = surface.positions(target.vertices, target.triangles)
        normals = surface_normals(surface, target.vertices, target.triangles)
    else:
        rest = mapped
    scale = displacement_scale(src, triangles, rest, triangles)
    jacobians = rbf.jacobian(src) if displacement == "local" else None
    stable = feature_index[np.asarray(stable_features, np.int64)]
    pose = None
    if head_mode == "pose3d":
        if np.asarray(source_vertices).shape[1] != 2:
            raise InputError("retarget: head_motion pose3d is for monocular (2D) captures; a 3D capture's "
                            "head motion is measured in 3D by 'separate'")
        if image_size is None:
            raise InputError("retarget: head_motion pose3d needs the frames (connect inputs.frame)")
        width, height = image_size
        centre = np.array([(width - 1) / 2, (height - 1) / 2])
        pose = HeadPose(np.asarray(source_vertices, np.float64), feature_index, stable, centre,
                        focal or float(width))
    return Rig(src, rest, triangles, feature_index, stable, scale, rbf, jacobians, surface, normals, lift,
               head_mode, axes, pose)
