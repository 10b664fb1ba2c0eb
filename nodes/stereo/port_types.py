"""Port types of the stereo nodes: the calibration of a camera pair."""

from __future__ import annotations

from nodeflow.ports import Value
from nodes.stereo.calibration import StereoCalibration

CALIBRATION = Value(StereoCalibration)
