"""The capture nodes load only the capture library: not the ASM, retargeting, stereo or matplotlib."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CAPTURE_NODES = ["nodes.lk_tracker", "nodes.particle_filter", "nodes.laplacian_init", "nodes.lm_mesh_tracker",
                 "nodes.delaunay", "nodes.feature_vertices", "nodes.tracking_monitor",
                 "nodes.lk_vertex_tracker"]
FORBIDDEN = ("nodes.asm", "nodes.retarget", "nodes.stereo", "matplotlib")


@pytest.mark.parametrize("module", CAPTURE_NODES)
def test_capture_node_imports_no_other_library(module):
    code = (f"import sys, json; import {module}; "
            "print(json.dumps(sorted(sys.modules)))")
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                       check=True).stdout)
    bad = [m for m in loaded if m.startswith(FORBIDDEN)]
    assert not bad, f"importing {module} loads {bad}"
