"""The tracking library of the monocular capture (SPEC §1–2), plain functions and small classes.

Node modules in :mod:`nodes` are thin adapters over these; nothing here
imports a node module, the ASM, retargeting, stereo or matplotlib at import
time.

* :mod:`~nodes.capture.meshing` — the uniform face mesh (Triangle) and re-posing it;
* :mod:`~nodes.capture.harmonic` — the cotangent Laplace–Beltrami operator and the eq. 9 solver;
* :mod:`~nodes.capture.lk` — pyramidal Lucas–Kanade per feature point;
* :mod:`~nodes.capture.particles` — CONDENSATION per feature point;
* :mod:`~nodes.capture.raster` — pixel tables, triangle labels, bilinear sampling;
* :mod:`~nodes.capture.photometric` — reference pixels and the data terms (eqs. 2–3);
* :mod:`~nodes.capture.mesh_model` — per-mesh operators: smoothness (eq. 4), band solver;
* :mod:`~nodes.capture.lm` — the Levenberg–Marquardt step (eq. 5) with the landmark anchor;
* :mod:`~nodes.capture.folds` — folded triangles and the orientation-preserving step limit;
* :mod:`~nodes.capture.keyframes` — keyframe references for appearance that changes.
"""
