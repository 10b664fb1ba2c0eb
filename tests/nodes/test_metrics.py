"""Metrics: the formulas on arrays with known answers."""

from __future__ import annotations

import numpy as np

from nodes.metrics import drift, error_summary, jitter


def test_jitter_is_zero_for_constant_velocity_and_known_for_alternation():
    t = np.arange(10)[:, None, None] * np.array([[[1.0, 2.0]]])
    assert jitter(t) == 0.0
    alt = np.zeros((6, 1, 2))
    alt[1::2, 0, 0] = 1.0
    assert np.isclose(jitter(alt), 2.0)


def test_drift_and_summary():
    e = np.r_[np.full(20, 0.2), np.full(20, 0.6)]
    assert np.isclose(drift(e), 3.0)
    s = error_summary(np.r_[np.arange(100.0), np.nan])
    assert s["median"] == 49.5 and np.isclose(s["p95"], 94.05) and s["max"] == 99


def test_streaming_histogram_percentiles_match_exact_ones():
    from nodes.metrics import ErrorHistogram

    rng = np.random.default_rng(0)
    e = rng.gamma(2.0, 0.2, 50000)
    h = ErrorHistogram()
    for chunk in np.array_split(e, 37):
        h.add(chunk)
    assert abs(h.percentile(50) - np.median(e)) <= 0.0005
    assert abs(h.percentile(95) - np.percentile(e, 95)) <= 0.0005
    assert h.n == e.size and h.max == e.max()
