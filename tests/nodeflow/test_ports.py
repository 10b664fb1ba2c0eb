"""Port types: compatibility at load time and checks on packets."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from nodeflow.ports import ANY, Array, Value


def test_array_compatibility():
    pts = Array(("N", 2), "float32")
    assert pts.mismatch(Array(("M", 2), "float32")) is None
    assert pts.mismatch(Array(("N", 3), "float32")) == "dimension 2 is 2 here but 3 there"
    assert pts.mismatch(Array(("N", 2), "float64")) == "dtype is float32 here but float64 there"
    assert pts.mismatch(Array(("N",), "float32")) == "2 dimensions here but 1 there"
    assert pts.mismatch(Array((..., 2))) is None
    assert pts.mismatch(Array((..., 3))) == "trailing dimension is 2 here but 3 there"
    assert pts.mismatch(ANY) is None
    assert pts.mismatch(Value(int)) is not None


def test_value_compatibility_follows_subclasses():
    assert Value(bool).mismatch(Value(int)) is None
    assert Value(int).mismatch(Value(bool)) is not None
    assert Value((int, float)).mismatch(Value(float)) is not None


def test_array_check_messages():
    pts = Array(("N", 2), "float32")
    assert pts.check(np.zeros((5, 2), np.float32)) is None
    assert "got float64" in pts.check(np.zeros((5, 2)))
    assert "got (5, 3)" in pts.check(np.zeros((5, 3), np.float32))
    assert "numpy array" in pts.check([1, 2])
    square = Array(("N", "N"))
    assert square.check(np.zeros((3, 3))) is None
    assert "N must agree" in square.check(np.zeros((3, 4)))


@given(st.lists(st.integers(1, 5), min_size=1, max_size=4))
def test_ellipsis_accepts_any_leading_dims(dims):
    spec = Array((..., dims[-1]), "float64")
    assert spec.check(np.zeros(dims)) is None
    assert spec.check(np.zeros([*dims[:-1], dims[-1] + 1])) is not None
