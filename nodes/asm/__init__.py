"""An Active Shape Model (Cootes, Taylor, Cooper & Graham 1995) for the iBUG 68-point markup.

``layout`` (the markup's contours, groups, mirror map), ``shape_model``
(Procrustes alignment, PCA point distribution model), ``profiles`` (gray-level
derivative profiles along contour normals and their Mahalanobis models),
``detect`` (OpenCV cascades), ``occlusion`` (occluded training faces, the
covered classifier), ``model_file`` (the shipped ``.npz``), ``train``, ``fit``
(multi-resolution search) and ``evaluate``.
"""
