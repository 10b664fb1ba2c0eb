"""The speed comparison against another commit: its per-pair ratios and its messages on a bad checkout."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_speed_against as against


def test_summary_takes_each_pairs_own_ratio_and_only_clips_both_sides_timed() -> None:
    pairs = [{"this": {"a": 12.0, "b": 20.0}, "other": {"a": 10.0}},
             {"this": {"a": 9.0, "b": 21.0}, "other": {"a": 10.0}},
             {"this": {"a": 15.0, "b": 22.0}, "other": {"a": 12.0}}]
    out = against.summary(pairs)
    assert list(out) == ["a"]  # "b" has no time of the other commit
    assert out["a"]["this_ms"] == [12.0, 9.0, 15.0]
    assert out["a"]["other_ms"] == [10.0, 10.0, 12.0]
    assert out["a"]["ratio"] == pytest.approx([1.2, 0.9, 1.25])  # 15/12, not the ratio of the medians


def test_a_folder_that_is_not_a_checkout_is_named(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=r"no benchmarks/bench_capture_speed\.py"):
        against.run_speed_benchmark(sys.executable, tmp_path, [])


def test_a_python_that_cannot_run_the_benchmark_is_named(tmp_path: Path) -> None:
    script = tmp_path / "benchmarks" / "bench_capture_speed.py"
    script.parent.mkdir()
    script.write_text("import a_module_no_environment_has\n")
    with pytest.raises(SystemExit, match="cannot run"):
        against.run_speed_benchmark(sys.executable, tmp_path, [])
