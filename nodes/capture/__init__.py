"""The tracking library of the monocular capture (SPEC §1–2), plain functions and small classes.

Node modules in :mod:`nodes` are thin adapters over these; nothing here
imports a node module, the ASM, retargeting, stereo or matplotlib at import
time.

* :mod:`~nodeflow_capture.capture.meshing` — the uniform face mesh (Triangle) and re-posing it;
* :mod:`~nodeflow_capture.capture.harmonic` — the cotangent Laplace–Beltrami operator and the eq. 9 solver;
* :mod:`~nodeflow_capture.capture.lk` — pyramidal Lucas–Kanade per feature point;
* :mod:`~nodeflow_capture.capture.particles` — CONDENSATION per feature point;
* :mod:`~nodeflow_capture.capture.raster` — pixel tables, triangle labels, bilinear sampling;
* :mod:`~nodeflow_capture.capture.photometric` — reference pixels and the data terms (eqs. 2–3);
* :mod:`~nodeflow_capture.capture.mesh_model` — per-mesh operators: smoothness (eq. 4), band solver;
* :mod:`~nodeflow_capture.capture.lm` — the Levenberg–Marquardt step (eq. 5) with the landmark anchor;
* :mod:`~nodeflow_capture.capture.folds` — folded triangles and the orientation-preserving step limit;
* :mod:`~nodeflow_capture.capture.keyframes` — keyframe references for appearance that changes.
"""
