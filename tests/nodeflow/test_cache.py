"""Cache keys cover the code a node runs: its module and the project modules that module imports."""

from __future__ import annotations

from pathlib import Path

from nodeflow_capture.feature_vertices import FeatureVertices
from nodeflow_capture.lm_mesh_tracker import LMMeshTracker

from nodeflow import cache


def _fresh() -> None:
    cache.code_hash.cache_clear()
    cache.module_closure.cache_clear()
    cache.source_hash.cache_clear()


def test_closure_follows_imports_of_helpers():
    names = {name for name, _ in cache.module_closure("nodeflow_capture.lm_mesh_tracker")}
    capture = "nodeflow_capture.capture"
    assert {f"{capture}.lm", f"{capture}.photometric", f"{capture}.raster", f"{capture}.harmonic",
            "nodeflow_capture.types"} <= names
    forbidden = tuple(f"nodeflow_capture.{lib}" for lib in ("asm", "retarget", "stereo"))
    assert not any(n.startswith(forbidden) for n in names)


def test_editing_a_helper_changes_the_key_of_the_nodes_that_use_it(monkeypatch):
    _fresh()
    lm_before, fv_before = cache.code_hash(LMMeshTracker), cache.code_hash(FeatureVertices)
    real = cache.source_hash.__wrapped__

    def edited(path: Path) -> str:
        return "edited" if path.name == "raster.py" else real(path)

    monkeypatch.setattr(cache, "source_hash", edited)
    cache.code_hash.cache_clear()
    try:
        assert cache.code_hash(LMMeshTracker) != lm_before
        assert cache.code_hash(FeatureVertices) == fv_before
    finally:
        cache.code_hash.cache_clear()


def test_relative_and_function_level_imports_are_followed(tmp_path, monkeypatch):
    pkg = tmp_path / "plugpkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "helper.py").write_text("X = 1\n")
    (pkg / "other.py").write_text("Y = 2\n")
    (pkg / "node.py").write_text("from .sub import helper\n\ndef f():\n    import plugpkg.other\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    _fresh()
    names = {name for name, _ in cache.module_closure("plugpkg.node")}
    assert names == {"plugpkg", "plugpkg.node", "plugpkg.sub", "plugpkg.sub.helper", "plugpkg.other"}
    _fresh()
