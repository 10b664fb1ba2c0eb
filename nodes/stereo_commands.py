"""``nodeflow calibrate``: stereo calibration from chessboard image pairs, written as OpenCV YAML.

Registered through the ``nodeflow.commands`` entry point::

    nodeflow calibrate "calib/left_*.png" "calib/right_*.png" --board 9x6 --square 25 -o calibration.yaml
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

from nodeflow_capture.stereo.chessboard import calibrate_pairs

from nodeflow.errors import EXIT_OK, UserError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``calibrate`` to the ``nodeflow`` command line."""
    cal = sub.add_parser("calibrate", help="stereo calibration from chessboard image pairs")
    cal.add_argument("left", help="left images: a glob pattern (quoted) or a folder")
    cal.add_argument("right", help="right images, paired with the left ones in sorted order")
    cal.add_argument("--board", default="9x6", help="inner corners COLSxROWS (default 9x6)")
    cal.add_argument("--square", type=float, default=25.0, help="square size, mm (default 25)")
    cal.add_argument("-o", "--out", type=Path, default=Path("calibration.yaml"), help="YAML to write")
    cal.set_defaults(handler=_calibrate)


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _images(pattern: str) -> list[Path]:
    """The images of a folder, or those a glob pattern matches, sorted by name."""
    if Path(pattern).is_dir():
        names = sorted(p for p in Path(pattern).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    else:
        names = sorted(Path(p) for p in glob.glob(pattern))
    if not names:
        raise UserError(f"no images match {pattern}")
    return names


def _board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--board must be COLSxROWS inner corners, e.g. 9x6, not '{text}'") from None
    if cols < 2 or rows < 2:
        raise UserError(f"--board {text}: at least 2x2 inner corners")
    return cols, rows


def _calibrate(args: argparse.Namespace) -> int:
    if args.square <= 0:
        raise UserError("--square must be a positive size in mm")
    calibration, report = calibrate_pairs(
        _images(args.left), _images(args.right), _board(args.board), args.square
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    calibration.save(args.out)
    print(
        f"{len(report.used)} pairs used"
        + (
            f", {len(report.skipped)} skipped (board not found in both views: {', '.join(report.skipped)})"
            if report.skipped
            else ""
        )
    )
    print(
        f"RMS reprojection error: left {report.rms_left:.3f} px, right {report.rms_right:.3f} px, "
        f"stereo {report.rms_stereo:.3f} px"
    )
    print(
        f"baseline {calibration.baseline_mm:.2f} mm; image size {calibration.image_size[0]}x"
        f"{calibration.image_size[1]}"
    )
    print(f"wrote {args.out}")
    return EXIT_OK
