"""Fixtures of the node tests."""

from __future__ import annotations

import pytest
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.markup import load_markup
from nodeflow_capture.synthetic_face import SyntheticFace


@pytest.fixture(scope="module")
def scene():
    """A synthetic face's first frame and its mesh (about 250 vertices)."""
    src = SyntheticFace("s", SyntheticFace.Params(frames=1, noise=0.5, brightness=0))
    src.open()
    _, out = next(iter(src.packets()))
    markup = load_markup("capture44")
    return out["frame"], build_mesh(markup.select(out["landmarks"]), markup, 250)
