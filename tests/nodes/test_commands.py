"""``nodeflow asm train`` and ``nodeflow asm eval`` end to end on a few shared faces."""

from __future__ import annotations

import json

import numpy as np
from nodeflow_capture.asm.model_file import ASMModel

from nodeflow.cli import main


def test_train_then_eval_writes_a_model_a_report_and_a_curve(shared_data, tmp_path, capsys):
    faces = shared_data / "faces68" / "train"
    model_path = tmp_path / "small.npz"
    assert main(["asm", "train", "--data", str(faces), "--out", str(model_path), "--max-faces", "16",
                 "--no-progress"]) == 0
    model = ASMModel.load(model_path)
    assert model.meta["training_faces"] == 16 and len(model.meta["validation_faces"]) > 100
    out = tmp_path / "eval"
    assert main(["asm", "eval", "--data", str(faces), "--model", str(model_path), "--limit", "6",
                 "-o", str(out), "--no-progress"]) == 0
    report = json.loads((out / "eval.json").read_text())
    assert report["summary"]["faces"] == 6 and len(report["faces"]) == 6
    assert (out / "ced.png").stat().st_size > 5000
    text = capsys.readouterr().out
    assert "mean NME" in text and "detection rate" in text
    detected = [f for f in report["faces"] if f["detected"]]
    assert all(np.isfinite(f["nme"]) for f in detected)


def test_eval_without_data_or_with_a_bad_model_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("nonsense")
    assert main(["asm", "eval", "--data", str(tmp_path), "--model", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "not a readable ASM model" in err
    assert main(["asm", "train", "--data", str(tmp_path / "absent"), "--out", str(tmp_path / "m.npz")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "does not exist" in err


def test_asm_train_needs_an_out_file_and_never_writes_over_the_shipped_model(tmp_path, capsys):
    import pytest
    from nodeflow_capture.asm.model_file import DEFAULT_MODEL

    with pytest.raises(SystemExit):
        main(["asm", "train", "--data", str(tmp_path)])
    assert "--out" in capsys.readouterr().err
    assert main(["asm", "train", "--data", str(tmp_path), "--out", str(DEFAULT_MODEL)]) == 1
    assert "is the shipped model" in capsys.readouterr().err
