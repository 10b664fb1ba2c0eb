"""The default cartoon target: exact, symmetric landmarks where the features are drawn."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.retarget.cartoon import INK, LIPS, MOUTH, SKIN, cartoon_face


def test_landmarks_are_symmetric_inside_the_canvas_and_on_the_drawing():
    img, pts = cartoon_face(512)
    assert img.shape == (512, 512, 3) and pts.shape == (68, 2)
    assert (pts > 0).all() and (pts < 512).all()
    centre = pts[[27, 28, 29, 30, 33, 51, 57, 62, 66, 8]][:, 0].mean()
    mirrored = pts[ibug68().mirror] * [-1, 1] + [2 * centre, 0]
    np.testing.assert_allclose(mirrored, pts, atol=1e-9)

    def colour(p):
        x, y = np.round(p).astype(int)
        return tuple(int(v) for v in img[y, x])

    for eye in (slice(36, 42), slice(42, 48)):
        assert colour(pts[eye].mean(axis=0)) == INK, "a pupil at each eye's centre"
    assert colour(pts[60:68].mean(axis=0)) in (MOUTH, LIPS)
    assert colour(pts[27] - [0, 20]) == SKIN, "skin between the brows"


def test_the_cartoon_is_the_same_every_time():
    a, pa = cartoon_face(256)
    b, pb = cartoon_face(256)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(pa, pb)
