"""The base of the nodes that need the stereo rig's calibration: a static file or a packet.

The calibration comes either as a static file (``static: {calibration:
calibration.yaml}``, OpenCV YAML as ``nodeflow calibrate`` writes it) or as
a packet (``inputs: {camera: src.calibration@latest}``, e.g. from
SyntheticStereo).
"""

from __future__ import annotations

from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.stereo.port_types import CALIBRATION

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Static


class Calibrated(Node):
    """A node with the rig's calibration from ``static.calibration`` or ``inputs.camera``."""

    calibration = Static(StereoCalibration.load, optional=True, description="stereo calibration YAML")
    camera = Input(CALIBRATION, optional=True, description="the calibration as a packet (hold it @latest)")

    def rig(self, camera: StereoCalibration | None) -> StereoCalibration:
        """The static calibration, else the packet; a clear error when there is neither."""
        calibration = self.static.get("calibration") or camera
        if calibration is None:
            raise UserError(f"{self.id}: no calibration — give static: {{calibration: FILE}} or connect "
                            "inputs.camera")
        return calibration
