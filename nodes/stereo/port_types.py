"""Port types of the stereo nodes: the calibration of a camera pair."""

from __future__ import annotations

from nodeflow_capture.stereo.calibration import StereoCalibration

from nodeflow.ports import Value

CALIBRATION = Value(StereoCalibration)
