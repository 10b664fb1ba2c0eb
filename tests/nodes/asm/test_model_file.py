"""The shipped model file loads; foreign, old and corrupt files are refused with a clear message."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nodeflow_capture.asm.model_file import DEFAULT_MODEL, FORMAT_VERSION, ASMModel
from nodeflow_capture.errors import InputError


def test_the_shipped_model_loads_and_records_its_held_out_faces():
    model = ASMModel.load()
    assert DEFAULT_MODEL.stat().st_size < 10e6
    assert model.shape_model.mean.shape == (68, 2)
    assert len(model.meta["validation_faces"]) > 100
    assert model.stages and model.basis is not None


def test_save_and_load_round_trip(tmp_path):
    model = ASMModel.load()
    model.save(tmp_path / "m.npz")
    again = ASMModel.load(tmp_path / "m.npz")
    np.testing.assert_allclose(again.shape_model.modes, model.shape_model.modes, rtol=1e-6)
    np.testing.assert_allclose(again.stages[0].weights, model.stages[0].weights, rtol=1e-6)
    np.testing.assert_allclose(again.covered.weights, model.covered.weights, rtol=1e-6)
    np.testing.assert_allclose(again.covered.scale, model.covered.scale, rtol=1e-6)
    assert again.settings == model.settings


def test_a_model_of_another_format_version_is_refused(tmp_path):
    with np.load(DEFAULT_MODEL) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["meta"]))
    header["format_version"] = FORMAT_VERSION + 1
    arrays["meta"] = np.array(json.dumps(header))
    path = tmp_path / "future.npz"
    np.savez(path, **arrays)
    with pytest.raises(InputError, match="format version"):
        ASMModel.load(path)


@pytest.mark.parametrize("content", [b"", b"not a zip at all", b"PK\x03\x04broken"])
def test_a_corrupt_model_file_is_refused(tmp_path, content):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    with pytest.raises(InputError, match="not a readable ASM model"):
        ASMModel.load(path)


def test_a_foreign_npz_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, meta=np.array(json.dumps({"format": "something-else"})), x=np.zeros(3))
    with pytest.raises(InputError, match="not an ASM model file"):
        ASMModel.load(path)


def test_a_missing_model_file_says_how_to_make_one(tmp_path):
    with pytest.raises(InputError, match="nodeflow asm train"):
        ASMModel.load(tmp_path / "none.npz")
