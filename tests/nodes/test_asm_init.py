"""ASMInit: variants, no-face handling, re-detection seeded from the last shape."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from nodeflow_capture.asm_init import ASMInit, NoFaceError
from nodeflow_capture.face_images import ASTRONAUT, shipped_image
from nodeflow_capture.types import Frame

from nodeflow.errors import UserError


def _node(**params) -> ASMInit:
    node = ASMInit("init", ASMInit.Params(**params))
    node.open()
    return node


def _astronaut() -> Frame:
    return Frame(0, 0.0, shipped_image(ASTRONAUT))


def _blank() -> Frame:
    rng = np.random.default_rng(0)
    return Frame(0, 0.0, cv2.GaussianBlur(rng.integers(0, 255, (360, 640), dtype=np.uint8), (0, 0), 2))


def test_asm_finds_the_astronaut_face_and_emits_68_landmarks_and_44_points():
    node = _node()
    out = node.process(0, _astronaut())
    assert out["found"] and out["points"].shape == (44, 2) and out["landmarks"].shape == (68, 2)
    assert np.isfinite(out["score"]) and out["ms"] > 0
    eyes = out["landmarks"][[36, 45]]
    assert 200 < eyes[:, 0].mean() < 260 and 60 < eyes[:, 1].mean() < 140
    assert node.process(1, _astronaut()) is None, "no search until re-detection is asked for"
    again = node.process(2, _astronaut(), redetect=True)
    assert again["found"]
    assert np.abs(again["landmarks"] - out["landmarks"]).max() < 6.0
    node.close()


def test_box_variant_places_the_mean_shape_without_search():
    out = _node(variant="box").process(0, _astronaut())
    assert out["found"] and np.isnan(out["score"])


def test_file_variant_reads_the_first_frame_and_needs_its_file(tmp_path):
    with pytest.raises(UserError, match=r"needs params\.points"):
        _node(variant="file")
    pts = np.column_stack([np.linspace(100, 300, 68), np.linspace(50, 250, 68)])
    path = tmp_path / "first.json"
    path.write_text(json.dumps(pts.tolist()))
    out = _node(variant="file", points=str(path)).process(0, _blank())
    np.testing.assert_allclose(out["landmarks"], pts, atol=1e-4)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(pts[:10].tolist()))
    with pytest.raises(UserError, match="10 points"):
        _node(points=str(bad))


def test_a_face_less_clip_reports_no_face_and_ends_with_no_face_error():
    node = _node()
    for t in range(3):
        out = node.process(t, _blank())
        assert out["found"] is False and "points" not in out
    with pytest.raises(NoFaceError, match="no face was found in any of the 3 frames"):
        node.close()


def test_the_batch_cache_key_follows_the_model_file(tmp_path):
    import os
    import shutil

    from nodeflow_capture.asm.model_file import DEFAULT_MODEL

    copy = tmp_path / "model.npz"
    shutil.copy(DEFAULT_MODEL, copy)
    node = ASMInit("init", ASMInit.Params(model=str(copy)))
    before = node.cache_token()
    os.utime(copy, ns=(1, 1))
    assert node.cache_token() != before
    assert str(copy) in before
    from nodeflow.cache import module_closure

    # the search code is in the key
    assert "nodeflow_capture.asm.fit" in dict(module_closure("nodeflow_capture.asm_init"))


def _seen(node: ASMInit, frame: Frame, box_scale: float) -> np.ndarray:
    """Run ``node`` on ``frame`` (a face found), then show it the face as vertices spanning
    ``box_scale`` times the landmarks' width about their centre (a valid capture), and ask again."""
    first = node.process(0, frame)
    centre = first["landmarks"].mean(axis=0)
    half = box_scale * np.ptp(first["landmarks"][:, 0]) / 2
    face = (centre + half * np.array([[-1, -1], [1, 1], [-1, 1], [1, -1]])).astype(np.float32)
    assert node.process(1, frame, face=face) is None
    return first["landmarks"]


def test_a_redetection_smaller_than_the_face_just_lost_and_inside_it_is_refused():
    """An object over the mouth takes the face away and a cascade finds one on an eye: that box is a
    part of the lost face, not a face."""
    node = _node()
    _seen(node, _astronaut(), 3.0)  # the face seen was three times wider than what is found now
    assert node.process(2, _astronaut(), redetect=True)["found"] is False
    assert _node(part_share=0.0).process(0, _astronaut())["found"]
    wide = _node(part_share=0.0)
    _seen(wide, _astronaut(), 3.0)
    assert wide.process(2, _astronaut(), redetect=True)["found"], "part_share 0 refuses none"
    same = _node()
    _seen(same, _astronaut(), 1.0)
    assert same.process(2, _astronaut(), redetect=True)["found"], "the face itself is found again"
    later = _node(part_frames=3)
    _seen(later, _astronaut(), 3.0)
    for t in range(2, 6):
        later.process(t, _astronaut())  # no face given: frames since it was last seen
    assert later.process(6, _astronaut(), redetect=True)["found"], "long after, a smaller face is a face"


def _covered_mouth() -> Frame:
    image = shipped_image(ASTRONAUT).copy()
    out = _node().process(0, _astronaut())
    mouth = out["landmarks"][48:68].mean(axis=0)
    width = np.ptp(out["landmarks"][:, 0])
    cv2.ellipse(image, (int(mouth[0]), int(mouth[1])), (int(0.25 * width), int(0.15 * width)), 0, 0, 360,
                (40, 40, 40), -1)  # the face is still detected; its fit finds half the landmarks covered
    return Frame(0, 0.0, image)


def test_a_redetection_of_a_face_covered_for_the_most_part_waits_for_it_to_clear():
    """A mesh made while an object covers the mouth would hold the object in its reference."""
    node = _node()
    _seen(node, _astronaut(), 1.0)
    assert node.process(2, _covered_mouth(), redetect=True)["found"] is False
    assert node.process(3, _astronaut())["found"], "still looking: found once the face is clear"
    assert _node().process(0, _covered_mouth())["found"], "the first frame is taken as it is"
    lenient = _node(max_covered=1.0)
    _seen(lenient, _astronaut(), 1.0)
    assert lenient.process(2, _covered_mouth(), redetect=True)["found"]
