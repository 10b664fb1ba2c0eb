"""JSON files hold no bare NaN: other tools' parsers reject it."""

from __future__ import annotations

import json

import numpy as np

from nodeflow.jsonfile import dumps, json_safe


def test_non_finite_numbers_become_null_everywhere():
    doc = {"a": float("nan"), "b": [1.0, float("inf"), {"c": np.float32("nan")}], "d": np.float64(2.5),
           "e": (np.int64(3), -float("inf")), "f": "NaN"}
    text = dumps(doc)
    assert json.loads(text) == {"a": None, "b": [1.0, None, {"c": None}], "d": 2.5, "e": [3, None],
                                "f": "NaN"}
    assert "NaN" not in text.replace('"NaN"', "")
    assert json_safe(1) == 1
