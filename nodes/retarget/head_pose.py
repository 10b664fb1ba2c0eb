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
from nodeflow_capture.geometry import project_with_jacobian
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.rbf import MultiquadricRBF
from nodeflow_capture.retarget.similarity import fit_similarity
from nodeflow_capture.retarget.surface import project_front
from nodeflow_capture.retarget.targets import load_target3d

EYE_CORNERS = (19, 25)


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
        self.first, self.stable = first, np.asarray(stable)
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
        distance = focal * scale
        guess = np.array([(mean[0] - centre[0]) * distance / focal, (mean[1] - centre[1]) * distance / focal,
                          distance])
        self.pose0 = self._solve(first, np.zeros(3), guess)
        self.last = self.pose0
        self.e0, projected0, self._basis0 = self._fit(first, self.pose0)
        self._rigid0 = projected0[self.stable]

    def _solve(self, vertices: np.ndarray, rvec: np.ndarray,
               tvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Head rotation (Rodrigues) and translation from the stable vertices, starting from a guess."""
        ok, r, t = cv2.solvePnP(self.model[self.stable], vertices[self.stable].astype(np.float64), self.k,
                                None, rvec.reshape(3, 1).copy(), tvec.reshape(3, 1).copy(),
                                useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
        return (r.ravel(), t.ravel()) if ok else (rvec, tvec)

    def _fit(self, vertices: np.ndarray,
             pose: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rigid head at ``pose`` against the vertices (V, 2).

        Returns
        -------
        expression : (V, 2) float64, mm — in-face-plane displacements that explain the offsets
        projected : (V, 2) float64, px — where the rigid head puts the vertices
        basis : (V, 2, 2) float64 — px per mm of in-face-plane displacement, at this pose
        """
        rotation = cv2.Rodrigues(pose[0])[0]
        projected, jacobian = project_with_jacobian(self.k @ np.hstack([rotation, pose[1].reshape(3, 1)]),
                                                    self.model)
        basis = jacobian[:, :, :2]
        normal = np.einsum("nki,nkj->nij", basis, basis) + 1e-9 * np.eye(2)
        rhs = np.einsum("nki,nk->ni", basis, vertices - projected)
        return np.linalg.solve(normal, rhs[..., None])[..., 0], projected, basis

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
        expression, projected, _ = self._fit(v, pose)
        moved = np.einsum("nij,nj->ni", self._basis0, expression - self.e0)
        return self.first + moved, fit_similarity(self._rigid0, projected[self.stable])
