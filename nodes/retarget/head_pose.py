"""The 3D head pose of a monocular capture, and its expression as seen from the first frame's pose.

A similarity of the image sees only in-plane head motion; a head turning
or nodding foreshortens the face, and that reaches a cartoon as expression.
Here the first frame's mesh is lifted to 3D — its own x-y layout (px scaled to
mm by the eye-corner distance) with the depth of a generic face (the
generated head, mapped through the feature points) — and every frame the
head's rotation and translation are found from the stable points
(``cv2.solvePnP``, a pinhole camera of focal length ``focal`` px). Each
vertex's offset from where the rigid head would put it is an expression
displacement in the face's plane (2 unknowns, 2 observations: one
linearised solve per vertex, all together), seen again from the first pose.
"""

from __future__ import annotations

import cv2
import numpy as np

from nodes.markup import load_markup
from nodes.retarget.rbf import MultiquadricRBF
from nodes.retarget.similarity import fit_similarity
from nodes.retarget.surface import project_front
from nodes.retarget.targets import load_target3d

EYE_CORNERS = (19, 25)


def _projection_jacobian(points: np.ndarray, focal: float) -> np.ndarray:
    """(n, 2, 3) d(pixel)/d(camera point) of a pinhole camera at camera-frame points (n, 3)."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    jac = np.zeros((len(points), 2, 3))
    jac[:, 0, 0] = jac[:, 1, 1] = focal / z
    jac[:, 0, 2] = -focal * x / z**2
    jac[:, 1, 2] = -focal * y / z**2
    return jac


class HeadPose:
    """Head pose per frame against a person-specific 3D face built on the first frame.

    Parameters
    ----------
    first : (V, 2) float, px — the first frame's mesh vertices (assumed near-frontal)
    feature_index : (44,) int — the feature vertices
    stable : (k,) int — vertices that follow the head (eye corners, nose, ...)
    centre : (2,) float — principal point, px (the image centre)
    focal : float — focal length, px
    """

    def __init__(self, first: np.ndarray, feature_index: np.ndarray, stable: np.ndarray, centre: np.ndarray,
                 focal: float):
        first = np.asarray(first, np.float64)
        self.first, self.stable, self.focal = first, np.asarray(stable), float(focal)
        self.k = np.array([[focal, 0, centre[0]], [0, focal, centre[1]], [0, 0, 1.0]])
        generic = load_target3d(load_markup("capture44"), vertices=2000)
        features = first[feature_index]
        iod_px = np.linalg.norm(features[EYE_CORNERS[0]] - features[EYE_CORNERS[1]])
        iod_mm = np.linalg.norm(generic.landmarks[EYE_CORNERS[0], :2] - generic.landmarks[EYE_CORNERS[1], :2])
        scale = iod_mm / max(iod_px, 1e-6)
        rbf = MultiquadricRBF.fit(features * [1.0, -1.0], generic.landmarks[:, :2], affine=True)
        surface = project_front(rbf(first * [1.0, -1.0]), generic.vertices, generic.triangles)
        depth = surface.positions(generic.vertices, generic.triangles)[:, 2]
        mean = first.mean(axis=0)
        self.model = np.column_stack([(first - mean) * scale, -(depth - depth.mean())])
        distance = self.focal * scale
        guess = np.array([(mean[0] - centre[0]) * distance / focal, (mean[1] - centre[1]) * distance / focal,
                          distance])
        self.pose0 = self._solve(first, np.zeros(3), guess)
        self.last = self.pose0
        self.e0 = self._expression(first, self.pose0)

    def _solve(self, vertices: np.ndarray, rvec: np.ndarray,
               tvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Head rotation (Rodrigues) and translation from the stable vertices, starting from a guess."""
        ok, r, t = cv2.solvePnP(self.model[self.stable], vertices[self.stable].astype(np.float64), self.k,
                                None, rvec.reshape(3, 1).copy(), tvec.reshape(3, 1).copy(),
                                useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
        return (r.ravel(), t.ravel()) if ok else (rvec, tvec)

    def _camera(self, pose: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        rotation = cv2.Rodrigues(pose[0])[0]
        return self.model @ rotation.T + pose[1], rotation

    def _project(self, points: np.ndarray) -> np.ndarray:
        return points[:, :2] / points[:, 2:3] * self.focal + self.k[:2, 2]

    def _expression(self, vertices: np.ndarray, pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """(V, 2) in-face-plane displacements (mm) that explain the offsets from the rigid head."""
        points, rotation = self._camera(pose)
        residual = vertices - self._project(points)
        basis = _projection_jacobian(points, self.focal) @ rotation[:, :2]
        normal = np.einsum("nki,nkj->nij", basis, basis) + 1e-9 * np.eye(2)
        rhs = np.einsum("nki,nk->ni", basis, residual)
        return np.linalg.solve(normal, rhs[..., None])[..., 0]

    def frontal(self, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vertices (V, 2) with the head back at its first pose, and the head's image similarity (3, 3).

        Returns
        -------
        frontal : (V, 2) float64, px — the same expression with the head as in the first frame
        motion : (3, 3) float64 — the similarity of the image that best follows the rigid head's motion
        """
        v = np.asarray(vertices, np.float64)
        pose = self._solve(v, *self.last)
        self.last = pose
        change = self._expression(v, pose) - self.e0
        points0, rotation0 = self._camera(self.pose0)
        moved = np.einsum("nij,nj->ni", _projection_jacobian(points0, self.focal) @ rotation0[:, :2], change)
        rigid0 = self._project(points0)[self.stable]
        rigid = self._project(self._camera(pose)[0])[self.stable]
        return self.first + moved, fit_similarity(rigid0, rigid)
