"""Nodes that write files into the run folder are never taken from the batch cache (they would write none)."""

from __future__ import annotations

import inspect

from nodeflow.registry import REGISTRY


def test_every_node_that_writes_into_the_run_folder_is_not_cacheable():
    types = [REGISTRY.get(name) for name in REGISTRY.names()]
    writers = [cls for cls in types if "output_path(" in inspect.getsource(cls)]
    assert {"Metrics", "ReferenceMetrics", "Metrics3D", "CaptureWriter"} <= {c.type_name for c in writers}
    cached = [c.type_name for c in writers if c.cacheable]
    assert not cached, f"these write files but would be taken from the cache: {cached}"
