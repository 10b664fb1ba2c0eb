"""The capture nodes load only the capture library: not the ASM, retargeting, stereo or matplotlib."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CAPTURE_NODES = [f"nodeflow_capture.{name}" for name in (
    "lk_tracker",
    "particle_filter",
    "laplacian_init",
    "lm_mesh_tracker",
    "delaunay",
    "feature_vertices",
    "tracking_monitor",
    "lk_vertex_tracker",
)]
FORBIDDEN = ("nodeflow_capture.asm", "nodeflow_capture.retarget", "nodeflow_capture.stereo",
             "matplotlib")


@pytest.mark.parametrize("module", CAPTURE_NODES)
def test_capture_node_imports_no_other_library(module):
    code = (f"import sys, json; import {module}; "
            "print(json.dumps(sorted(sys.modules)))")
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                       check=True).stdout)
    bad = [m for m in loaded if m.startswith(FORBIDDEN)]
    assert not bad, f"importing {module} loads {bad}"
