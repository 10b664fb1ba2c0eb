"""Build nodes/data/mean_shape_haar.json: the median iBUG-68 shape in OpenCV's Haar face box.

    python scripts/make_mean_shape.py [--data ../shared/data] [--limit 600]

For every training face whose landmarks' centre falls in exactly one
detection of ``haarcascade_frontalface_default``, the landmarks are expressed
in that box's coordinates (origin at its corner, unit = its width); the
per-coordinate median over the faces is the shape ``DetectorInit`` places in
a detection. The validation share is left out so that ASM evaluations (which
hold out the same names) stay fair.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from nodes.landmarks_io import read_pts
from nodes.shared_data import shared_data_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=shared_data_dir())
    parser.add_argument("--limit", type=int, default=600)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "nodes" / "data"
                        / "mean_shape_haar.json")
    args = parser.parse_args()
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    files = sorted((args.data / "faces68" / "train").rglob("*.pts"))
    files = [f for i, f in enumerate(files) if i % 5 != 0][: args.limit]
    shapes = []
    for f in tqdm(files, desc="faces"):
        pts = read_pts(f)
        gray = cv2.imread(str(f.with_suffix(".jpg")), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            continue
        boxes = cascade.detectMultiScale(gray, 1.1, 5, minSize=(60, 60))
        c = pts.mean(axis=0)
        inside = [b for b in boxes if b[0] < c[0] < b[0] + b[2] and b[1] < c[1] < b[1] + b[3]]
        if len(inside) == 1:
            x, y, w, _ = inside[0]
            shapes.append((pts - [x, y]) / w)
    mean = np.median(np.asarray(shapes), axis=0)
    spread = float(np.median(np.linalg.norm(np.asarray(shapes) - mean, axis=2)))
    args.out.write_text(json.dumps({
        "markup": "ibug68", "detector": "haarcascade_frontalface_default (scale 1.1, 5 neighbours)",
        "faces": len(shapes), "median_point_spread_box_widths": round(spread, 4),
        "made_by": "scripts/make_mean_shape.py", "shape": np.round(mean, 5).tolist()}, indent=1))
    print(f"{len(shapes)} faces; median point spread {spread:.3f} box widths; wrote {args.out}")


if __name__ == "__main__":
    main()
