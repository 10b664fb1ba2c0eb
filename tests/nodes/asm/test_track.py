"""The landmark fit of a tracked face: from the mean shape posed on the tracked points."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.asm.dataset import find_faces
from nodeflow_capture.asm.fit import fit_asm
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.track import fit_tracked, posed_start
from nodeflow_capture.markup import load_markup


def test_the_tracked_fit_equals_the_fit_from_the_posed_start_fitted_anew(shared_data):
    model = ASMModel.load()
    selection = load_markup("capture44").select(np.eye(68), np.float64)
    held_out = set(model.meta["validation_faces"])
    faces = [f for f in find_faces(shared_data / "faces68" / "train") if f.name in held_out][:3]
    assert faces
    rng = np.random.default_rng(1)
    for face in faces:
        gray, truth = face.load()
        points = selection @ truth + rng.normal(0, 2.0, (len(selection), 2))
        tracked = fit_tracked(model, gray, points, selection)
        anew = fit_asm(model, gray, posed_start(model, points, selection))
        np.testing.assert_allclose(tracked.points, anew.points, atol=1e-6)
        np.testing.assert_allclose(tracked.point_scores, anew.point_scores, rtol=1e-6, atol=1e-9)
