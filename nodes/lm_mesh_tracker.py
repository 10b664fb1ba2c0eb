"""LMMeshTracker: Levenberg–Marquardt mesh tracking (SPEC §2.3, eqs. 1–5).

Find the vertex positions ``x`` in frame ``t`` minimising
``E = E_data + λ E_smooth``. Each triangle maps affinely onto its displaced
version (eq. 1), so a reference pixel ``p`` lands at ``Σ_k β_k(p) x_k``.

Data term (``data_term``):

``triangle_sum`` (the paper, eqs. 2–3)
    per triangle ``(Σ_p I_r(p) − Σ_p I_t(f_T(p)))²``; residuals are divided
    by the mean pixel count per triangle (a constant) so λ is comparable.
``per_pixel`` (Sibbing et al. 2011)
    per pixel ``(I_r(p) − I_t(f_T(p)))²``.
``normalised``
    per pixel, after subtracting each triangle's mean on both sides.

``photometric: true`` fits a gain and bias between the reference and the
frame at every iteration (two cameras, exposure drift): with ``shading:
planar`` (the default) each is a plane over the face, so a light moving over
it is matched too (3D clip with a moving light: visible vertices 0.97 / 6.3
px median / p95 with one gain and bias, 0.39 / 2.96 with planes); where the
previous frame found pixels covered, its gain and bias stand in for them
(``shading_inertia``), so a hand coming in does not bend the planes towards
itself (3D hand clip, seeds 0 / 1 / 2: visible vertices 3.39 / 3.65 / 3.42 →
2.46 / 2.89 / 2.53 px p95 at the occlusion width 2, 2.09 / 2.40 / 2.20 at
1.5, the default). The reference
(``reference``) is the previous frame (the paper), the frame on which the
mesh was built (no drift), or both. The Jacobian of a pixel's value with
respect to vertex ``k`` is ``∇I_t(f(p)) β_k(p)``; normal equations are
accumulated per triangle (6x6 blocks) into a sparse matrix and solved with
damping ``μ diag(H)``.

Smoothness (``smoothness``): ``eq4`` and ``vector`` act on the
frame-to-frame displacement ``d = x − x_prev`` with chordal weights
(``ω_ij = ‖p_i − p_j‖``, ``ω_i = Σ_j ω_ij``): ``eq4`` is the paper's
``((1/ω_i) Σ_j ω_ij ‖d_i − d_j‖)²`` with the norm smoothed by ``eps``,
``vector`` the umbrella form ``‖(1/ω_i) Σ_j ω_ij (d_i − d_j)‖²``. Both let
small non-smooth increments accumulate over a clip (swirls in textureless
cheeks on real video). ``harmonic`` (default) penalises the cotangent
Laplacian of the deformation from the mesh's reference at interior vertices
— zero on any affine motion, so head rotation costs nothing — and keeps the
boundary vertices smooth from frame to frame; measured best on synthetic
ground truth and visibly regular on real clips. On the boundary, where the
cotangent Laplacian has no such linear precision, each vertex's deformation
from the affine combination of its neighbours that reproduces it is
penalised too (``boundary_shape``): frame-to-frame smoothness alone never
undoes a distortion, and a jaw dragged by a hand or a head turn came back
slowly if at all (3D hand clip: the covered vertices' p95 10 frames after
the hand left 3.8 px with it, 4.1 without; head turn visible vertices
0.30 / 2.48 px against 0.34 / 2.73). A head turn is no affine motion of
the face (the nose moves against the cheeks: parallax); the harmonic
smoothness leaves ``parallax`` (0.9) of it free once the tracked motion
shows the face's depth (:mod:`nodeflow_capture.capture.parallax`), less
on a frame whose image is blurred
(:func:`~nodeflow_capture.capture.lm.parallax_free`): on the 3D clips the
nose follows (head turn visible vertices 0.17 / 1.04 → 0.15 / 0.74 px
median / p95, the hand 2.09 → 1.85 px p95), carphone 3.79 → 3.82 % NME
(the whole share on every frame: 3.89 %; docs/accuracy.md). ``lam`` is relative: the
smoothness Hessian is scaled so that ``lam = 1`` weighs it like the data
term's mean curvature.

State: on a new mesh, the frame it arrives with becomes the reference (its
pixel table is built once); ``reset()`` forgets it. Initial guess
(``initial_guess``): the Laplacian guess input (or the previous positions
when they fit better: a jumped feature point must not mislead LM), the
previous velocity, or the previous positions ("zero" motion).

YAML::

    lm:
      type: LMMeshTracker
      inputs: {frame: src.frame, mesh: mesh.mesh@latest, guess: init.vertices,
               prev_frame: src.frame@prev, prev_vertices: lm.vertices@prev}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.keyframes import KeyframeSet
from nodeflow_capture.capture.lm import LMParams, covered_weights, track_frame
from nodeflow_capture.capture.mesh_model import MeshModel, boundary_vertices
from nodeflow_capture.capture.parallax import ParallaxDepth
from nodeflow_capture.capture.photometric import DATA_TERMS, Reference, make_reference
from nodeflow_capture.geometry import median_distance, rms_radius
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import CONFIDENCE, FRAME, MESH, POINTS, VERTICES, Frame, Mesh

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value


def vertex_visibility(mesh: Mesh, triangle_visibility: np.ndarray) -> np.ndarray:
    """(V,) float32: the mean visibility of each vertex's (F,) triangles."""
    corners = mesh.triangles.ravel()
    total = np.bincount(corners, weights=np.repeat(triangle_visibility, 3), minlength=mesh.n_vertices)
    return (total / np.maximum(np.bincount(corners, minlength=mesh.n_vertices), 1)).astype(np.float32)


class LMMeshTracker(Node):
    """Photometric mesh tracking by Levenberg–Marquardt from the Laplacian guess (eqs. 1–5)."""

    Params = LMParams

    frame = Input(FRAME, description="this frame")
    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    guess = Input(VERTICES, optional=True, description="initial guess (LaplacianInit)")
    prev_frame = Input(FRAME, optional=True, description="previous frame (back edge)")
    prev_vertices = Input(VERTICES, optional=True, description="previous result (back edge)")
    anchor = Input(POINTS, optional=True, description="an independent landmark estimate this frame, px "
                   "(LandmarkAnchor): pulls the feature vertices (anchor_weight)")
    anchor_confidence = Input(CONFIDENCE, optional=True, description="per anchor point, 0..1: scales its "
                              "pull (LandmarkAnchor.confidence)")
    prev_visibility = Input(CONFIDENCE, optional=True, description="previous frame's visibility (back "
                            "edge): covered feature vertices are not pulled by the anchor")
    vertices = Output(VERTICES, description="tracked vertices, px")
    residual = Output(Value(float), description="final cost per reference pixel, gray levels²")
    visibility = Output(CONFIDENCE, description="per vertex, 0..1: how well its triangles match the "
                        "reference (low: covered or changed; its position follows the smoothness); "
                        "only with occlusion handling")

    def open(self) -> None:
        self._term = DATA_TERMS[self.params.data_term]
        self.reset()

    def reset(self) -> None:
        self._model: MeshModel | None = None
        self._depth: ParallaxDepth | None = None
        self._first: Reference | None = None
        self._keyframes: KeyframeSet | None = None
        self._before_prev: np.ndarray | None = None
        self._shading: list[tuple[Reference, np.ndarray | None]] = []

    def _parallax_depth(self, mesh: Mesh) -> ParallaxDepth | None:
        """The depth estimate of a new mesh (``parallax``; the harmonic smoothness, the markup's nose)."""
        p = self.params
        if p.parallax <= 0 or p.smoothness != "harmonic":
            return None
        groups = np.array(load_markup(p.markup).group_of_points())
        if len(groups) != len(mesh.feature_index):
            return None
        nose = mesh.feature_index[groups == "nose"]
        return ParallaxDepth(mesh.vertices, nose, boundary_vertices(mesh.triangles)) if len(nose) else None

    def _shading_prior(self, refs: list[Reference]) -> list[np.ndarray | None]:
        """Per reference, its gain and bias coefficients on the previous frame (None: not used there)."""
        return [next((c for r, c in self._shading if r is ref), None) for ref in refs]

    def _trustworthy(self, x: np.ndarray, anchor: np.ndarray, seen: np.ndarray | None) -> bool:
        """Whether the mesh may become a keyframe: on the landmark estimate and uncovered."""
        gap = median_distance(x[self._model.mesh.feature_index], anchor)
        visible = seen is None or float(np.mean(seen >= 0.5)) > 0.75
        return visible and gap < self.params.keyframe_agreement * rms_radius(anchor)

    def process(self, timestamp: int, frame: Frame, mesh: Mesh, guess: np.ndarray | None = None,
                prev_frame: Frame | None = None,
                prev_vertices: np.ndarray | None = None,
                anchor: np.ndarray | None = None, anchor_confidence: np.ndarray | None = None,
                prev_visibility: np.ndarray | None = None) -> dict[str, Any]:
        p = self.params
        if self._model is None or self._model.mesh is not mesh or prev_vertices is None \
                or len(prev_vertices) != mesh.n_vertices:
            self._model = MeshModel(mesh, p.boundary_shape)
            self._depth = self._parallax_depth(mesh)
            self._first = make_reference(frame, mesh.vertices, mesh.triangles, p.pixel_step,
                                         p.min_gradient, p.max_pixels)
            if p.reference == "keyframes":
                self._keyframes = KeyframeSet(p.keyframes, p.keyframe_spacing)
                self._keyframes.offer(lambda: self._first, mesh.vertices[mesh.feature_index])
            self._before_prev = None
            self._shading = []
            out: dict[str, Any] = {"vertices": mesh.vertices.copy(), "residual": 0.0}
            if p.occlusion > 0:
                out["visibility"] = np.ones(mesh.n_vertices, np.float32)
            return out
        x_prev = np.asarray(prev_vertices, np.float64)
        if p.initial_guess == "laplacian" and guess is not None:
            starts = [np.asarray(guess, np.float64), x_prev]
        elif p.initial_guess == "previous_velocity" and self._before_prev is not None:
            starts = [2 * x_prev - self._before_prev]
        else:
            starts = [x_prev]
        refs = []
        if p.reference in ("first", "both"):
            refs.append(self._first)
        if p.reference in ("previous", "both") and prev_frame is not None:
            refs.append(make_reference(prev_frame, x_prev, mesh.triangles, p.pixel_step,
                                       p.min_gradient, p.max_pixels))
        if p.reference == "keyframes":
            refs.append(self._keyframes.closest(starts[0][mesh.feature_index]))
        if anchor is not None and len(anchor) != len(mesh.feature_index):
            anchor = None
        weights = prior = None
        if prev_visibility is not None and len(prev_visibility) == mesh.n_vertices:
            seen_before = np.asarray(prev_visibility, np.float64)
            weights, prior = seen_before[mesh.feature_index], seen_before.take(mesh.triangles).sum(axis=1) / 3
        if anchor_confidence is not None and len(anchor_confidence) == len(mesh.feature_index):
            trust = np.asarray(anchor_confidence, np.float64)
            weights = trust if weights is None else weights * trust
        smoothness = None
        if p.smoothness == "harmonic" and p.covered_stiffness > 0 and prior is not None:
            stiff = covered_weights(seen_before, p)
            if (stiff > 1).any():
                smoothness = self._model.stiffened_harmonic(stiff)
        x, cost, seen, shading = track_frame(self._model, refs, frame, starts, x_prev, p, anchor, weights,
                                             prior, self._term, smoothness,
                                             shading_prior=self._shading_prior(refs))
        self._before_prev = x_prev
        self._shading = list(zip(refs, shading, strict=True))
        if self._depth is not None:
            self._model.set_parallax(self._depth.add(x), p.parallax)
        if p.reference == "keyframes" and anchor is not None and self._trustworthy(x, anchor, seen):
            self._keyframes.offer(lambda: make_reference(frame, x, mesh.triangles, p.pixel_step,
                                                         p.min_gradient, p.max_pixels), x[mesh.feature_index])
        pixels = sum(len(r.intensity) for r in refs)
        out = {"vertices": x.astype(np.float32), "residual": cost / max(pixels, 1)}
        if seen is not None:
            out["visibility"] = vertex_visibility(mesh, seen)
        return out
