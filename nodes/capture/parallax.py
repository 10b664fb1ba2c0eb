"""The face's depth from its tracked motion: the shape of a head turn's parallax on the mesh.

A rigid head under weak perspective moves each vertex by an affine map of
its first-frame position plus its depth times one 2-vector of the turn:
``x_i(t) = A(t) p_i + b(t) + z_i w(t)`` — the nose tip moves further than
the cheeks behind it. The harmonic smoothness is free on the affine part
only, so the mesh lags the nose on a turn (3D head turn: the nose tip up to
9 px behind). The non-affine part of the tracked motion, ``r_i(t) = z_i w(t)``,
is then rank one over the frames (both axes, every frame, one spatial
shape ``z``), and the tracked mesh shows that shape well even while it
lags (over the first 10 frames of the turn its shape and the truth's
correlate at 0.996): :class:`ParallaxDepth` accumulates ``Σ_t r(t) r(t)ᵀ``
and takes its leading eigenvector (a few power iterations a frame, from the
last one) as the depth, for :meth:`~nodeflow_capture.capture.mesh_model.MeshModel.set_parallax`.

The estimate is used only once it is a head's relief: after
:data:`MIN_FRAMES` frames, the leading shape explaining :data:`MIN_SHARE` of
the non-affine motion, moving the vertices :data:`MIN_RMS` px (RMS), and the
nose standing out of the face's rim by :data:`MIN_RELIEF` standard
deviations of the shape. A 2D warp of a photograph or a talking face's
expression is another shape (relief 0.0–0.5 on the 2D synthetic clips; on
single_face the leading shape explains only 0.5–0.6 of the motion); a
turning head's nose stands 2–3 out (the 3D turn 2.9–3.0, carphone 2.0).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas

MIN_FRAMES = 10
"""Frames of motion before the estimate is used."""
MIN_SHARE = 0.7
"""Least share of the non-affine motion's energy its leading shape explains."""
MIN_RMS = 0.5
"""Least RMS, px per vertex and frame, of the motion the leading shape explains."""
MIN_RELIEF = 1.0
"""Least distance of the nose's mean from the rim's mean, in standard deviations of the shape."""


class ParallaxDepth:
    """Running estimate of a depth per vertex (unit norm, sign free) from a mesh's tracked positions.

    Parameters
    ----------
    reference : ndarray, (V, 2)
        The mesh's first-frame vertex positions, px.
    nose : ndarray, (k,) int
        Vertices on the nose (the feature vertices of the nose's landmarks).
    rim : ndarray, (b,) int
        Vertices on the mesh's boundary.
    """

    def __init__(self, reference: np.ndarray, nose: np.ndarray, rim: np.ndarray):
        self.reference = np.asarray(reference, np.float64)
        self.layout = np.c_[self.reference, np.ones(len(self.reference))]  # (V, 3): the affine motions
        self.layout_pinv = np.linalg.pinv(self.layout)  # (3, V)
        self.nose, self.rim = np.asarray(nose), np.asarray(rim)
        self.scatter = np.zeros((len(self.layout), len(self.layout)), order="F")  # its upper triangle
        self.frames = 0
        self.shape: np.ndarray | None = None

    def add(self, positions: np.ndarray) -> np.ndarray | None:
        """Take one frame's tracked positions (V, 2) px; return the depth (V,) once usable, else None.

        The scatter ``Σ r rᵀ`` is kept as its upper triangle (a BLAS rank-2 update, symmetric
        products), and the non-affine part ``r = d − L L⁺ d`` from the (V, 3) affine layout ``L``.
        """
        d = np.asarray(positions, np.float64) - self.reference
        r = d - self.layout @ (self.layout_pinv @ d)  # (V, 2)
        self.scatter = blas.dsyrk(1.0, r, 1.0, self.scatter, overwrite_c=1)
        self.frames += 1
        z = self.shape if self.shape is not None else r.sum(axis=1)
        for _ in range(3):
            z = blas.dsymv(1.0, self.scatter, z)
            norm = float(np.sqrt(z @ z))
            if not norm > 0:  # no non-affine motion yet (or none along the start): start again next frame
                self.shape = None
                return None
            z = z / norm
        self.shape = z
        explained, total = float(z @ blas.dsymv(1.0, self.scatter, z)), float(np.trace(self.scatter))
        if self.frames < MIN_FRAMES or not total > 0 or explained < MIN_SHARE * total:
            return None
        if np.sqrt(explained / (self.frames * len(z))) < MIN_RMS:
            return None
        relief = abs(float(z[self.nose].mean() - z[self.rim].mean())) / max(float(z.std()), 1e-300)
        return z if relief >= MIN_RELIEF else None
