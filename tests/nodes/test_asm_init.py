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
