"""The run folder's names: every array a capture writes is one that nodeflow_capture.io.run_folder names."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.io import run_folder
from nodeflow_capture.io.run_folder import CaptureKeys

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from tests.nodes.test_graphs import GRAPHS


def test_the_capture_arrays_are_the_named_ones(tmp_path):
    graph = load_graph(GRAPHS / "demo.yaml", inputs={"frames": 6}, out_dir=tmp_path,
                       overrides=["mesh_out.sequence=null", "show.video=null"])
    assert run_graph(graph, tmp_path, progress=False).status == "ok"
    named = {v for k, v in vars(CaptureKeys).items() if k.isupper()} | \
        {v for k, v in vars(run_folder.FrameKeys).items() if k.isupper()}
    with np.load(tmp_path / run_folder.CAPTURE_NPZ) as data:
        assert set(data.files) <= named, set(data.files) - named
        assert {CaptureKeys.VERTICES, CaptureKeys.VISIBILITY, CaptureKeys.LANDMARK_FIT} <= set(data.files)
    for name in (run_folder.CAPTURE_CSV, run_folder.OVERLAY_MP4, run_folder.METRICS_JSON,
                 run_folder.RETARGET_NPZ, run_folder.TARGET3D_NPZ, run_folder.MANIFEST_JSON):
        assert (tmp_path / name).is_file(), name
