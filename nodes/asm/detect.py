"""Face detection with OpenCV's cascades (shipped in ``cv2.data``): the box that starts the search.

The frontal cascade is tried upright, then on the image rotated by the
``angles`` (tilted heads), then the alternative frontal cascade, then the
profile cascade on the image and on its mirror image. The first that finds a
face wins; of its boxes the largest. Each kind of detection has its own mean
shape in box coordinates (learned by training), placed back through the
rotation or mirror it was found with.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.errors import InputError

CASCADES = {"frontal": "haarcascade_frontalface_default.xml",
            "frontal_alt2": "haarcascade_frontalface_alt2.xml",
            "profile": "haarcascade_profileface.xml"}


@dataclass(frozen=True)
class Detection:
    """A face box found in the image rotated by ``angle`` degrees (and mirrored when ``mirrored``).

    Attributes
    ----------
    kind : str
        Key of :data:`CASCADES`.
    box : (float, float, float, float)
        x, y, width, height in the rotated / mirrored image, px.
    angle : float
        Rotation of the image about its centre before detection, degrees.
    mirrored : bool
    image_size : (int, int)
        Width and height of the image.
    """

    kind: str
    box: tuple
    angle: float
    mirrored: bool
    image_size: tuple

    def _to_image(self) -> np.ndarray:
        """(3, 3) affine from the detection frame (rotated, mirrored image) to image pixels."""
        w, h = self.image_size
        back = np.vstack([cv2.invertAffineTransform(cv2.getRotationMatrix2D((w / 2, h / 2), self.angle, 1.0)),
                          [0.0, 0.0, 1.0]])
        if self.mirrored:
            back = np.array([[-1.0, 0.0, w - 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]) @ back
        return back

    @staticmethod
    def _map(affine: np.ndarray, points: np.ndarray) -> np.ndarray:
        return points @ affine[:2, :2].T + affine[:2, 2]

    def place(self, box_shape: np.ndarray) -> np.ndarray:
        """(N, 2) image points of a shape (N, 2) in box units (origin at the corner, unit = width).

        For a mirrored detection the box shape is that of the mirrored face, so
        its landmarks are renumbered through the mirror map.
        """
        x, y, bw, _ = self.box
        pts = self._map(self._to_image(), box_shape * bw + [x, y])
        return pts[ibug68().mirror] if self.mirrored else pts

    def to_box(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`place`: image points (N, 2) in box units."""
        if self.mirrored:
            points = points[ibug68().mirror]
        x, y, bw, _ = self.box
        return (self._map(np.linalg.inv(self._to_image()), points) - [x, y]) / bw

    @property
    def centre(self) -> np.ndarray:
        """(2,) the box centre in image pixels."""
        x, y, bw, bh = self.box
        return self._map(self._to_image(), np.array([x + bw / 2, y + bh / 2]))

    @property
    def width(self) -> float:
        return float(self.box[2])


class FaceDetector:
    """The largest face in a gray image, trying cascades, rotations and the mirror image in turn.

    Parameters
    ----------
    angles : sequence of float
        Rotations (degrees) tried with the frontal cascade after the upright image.
    min_neighbors : int
        Detections the upright frontal cascade needs to accept a face.
    fallback_neighbors : int
        Detections the fallbacks (rotated, second frontal, profile) need.
    confirm_fallbacks : bool
        Accept a fallback's face only when the other frontal cascade also sees
        one around its box. Each fallback is another chance of a false
        detection: in video, where the face can be found on a later frame,
        this keeps face-less footage face-less; on single photos it costs
        detections of turned and tilted faces.
    min_face : float
        Smallest face side as a share of the image's shorter side.
    work_width : int
        Images wider than this are scaled down for detection, px.
    """

    def __init__(self, angles: tuple = (-20.0, 20.0, -40.0, 40.0), min_neighbors: int = 3,
                 fallback_neighbors: int = 3, confirm_fallbacks: bool = False, min_face: float = 0.15,
                 work_width: int = 480, scale_factor: float = 1.1):
        self.cascades = {}
        for kind, name in CASCADES.items():
            cascade = cv2.CascadeClassifier(cv2.data.haarcascades + name)
            if cascade.empty():
                raise InputError(f"OpenCV's cascade {name} could not be loaded from {cv2.data.haarcascades}")
            self.cascades[kind] = cascade
        self.angles, self.min_neighbors = tuple(angles), min_neighbors
        self.fallback_neighbors, self.confirm_fallbacks = fallback_neighbors, confirm_fallbacks
        self.min_face, self.work_width, self.scale_factor = min_face, work_width, scale_factor

    def _boxes(self, kind: str, gray: np.ndarray, neighbors: int) -> np.ndarray:
        side = max(int(self.min_face * min(gray.shape)), 20)
        return np.asarray(self.cascades[kind].detectMultiScale(
            gray, self.scale_factor, neighbors, minSize=(side, side))).reshape(-1, 4)

    def _confirmed(self, img: np.ndarray, box: tuple, kind: str) -> bool:
        """Whether a second cascade also sees a face in (and around) a fallback's box."""
        x, y, bw, bh = box
        m = bw // 2
        crop = np.ascontiguousarray(img[max(y - m, 0): y + bh + m, max(x - m, 0): x + bw + m])
        other = "frontal_alt2" if kind == "frontal" else "frontal"
        side = max(int(0.4 * bw), 20)
        found = self.cascades[other].detectMultiScale(crop, self.scale_factor, 1, minSize=(side, side))
        return len(found) > 0

    def _attempts(self):
        """(cascade, rotation, mirrored, neighbours needed): the upright frontal try first."""
        yield "frontal", 0.0, False, self.min_neighbors
        for angle in self.angles:
            yield "frontal", angle, False, self.fallback_neighbors
        yield "frontal_alt2", 0.0, False, self.fallback_neighbors
        yield "profile", 0.0, False, self.fallback_neighbors
        yield "profile", 0.0, True, self.fallback_neighbors

    def candidates(self, gray: np.ndarray) -> list[Detection]:
        """Face boxes in a (H, W) uint8 image: the upright frontal one alone when that cascade finds a face,
        else the largest box of every fallback that finds one (confirmed, when asked), in trying order."""
        h, w = gray.shape
        s = min(1.0, self.work_width / w)
        small = gray if s == 1 else cv2.resize(gray, (round(w * s), round(h * s)),
                                               interpolation=cv2.INTER_AREA)
        sh, sw = small.shape
        found = []
        for kind, angle, mirrored, neighbors in self._attempts():
            img = small[:, ::-1] if mirrored else small
            if angle:
                rot = cv2.getRotationMatrix2D((sw / 2, sh / 2), angle, 1.0)
                img = cv2.warpAffine(img, rot, (sw, sh), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE)
            img = np.ascontiguousarray(img)
            boxes = self._boxes(kind, img, neighbors)
            if not len(boxes):
                continue
            x, y, bw, bh = max(boxes, key=lambda b: b[2] * b[3])
            upright = (kind, angle) == ("frontal", 0.0)
            if not upright and self.confirm_fallbacks and not self._confirmed(img, (x, y, bw, bh), kind):
                continue
            found.append(Detection(kind, (x / s, y / s, bw / s, bh / s), angle, mirrored, (w, h)))
            if upright:
                break
        return found

    def frontal_near(self, gray: np.ndarray, points: np.ndarray, margin: float = 0.6) -> list[Detection]:
        """Upright frontal faces in the region around ``points`` (N, 2) px, largest first.

        The region is the points' bounding box grown by ``margin`` of its size
        on every side; faces smaller than half the box are not looked for, so
        this costs a fraction of a full-frame :meth:`candidates`.
        """
        h, w = gray.shape
        lo, hi = np.min(points, axis=0), np.max(points, axis=0)
        size = float(max(hi - lo))
        x0, y0 = np.maximum(np.floor(lo - margin * size), 0).astype(int)
        x1, y1 = np.minimum(np.ceil(hi + margin * size), [w, h]).astype(int)
        crop = np.ascontiguousarray(gray[y0:y1, x0:x1])
        if crop.size == 0:
            return []
        s = min(1.0, 56.0 / max(size, 1.0))
        small = crop if s == 1 else cv2.resize(crop, (max(round(crop.shape[1] * s), 1),
                                                      max(round(crop.shape[0] * s), 1)),
                                               interpolation=cv2.INTER_AREA)
        side, top = max(int(0.6 * size * s), 24), max(int(1.8 * size * s), 25)
        boxes = np.asarray(self.cascades["frontal"].detectMultiScale(
            small, 1.2, self.min_neighbors, minSize=(side, side),
            maxSize=(top, top))).reshape(-1, 4)
        found = [Detection("frontal", (x / s + x0, y / s + y0, bw / s, bh / s), 0.0, False, (w, h))
                 for x, y, bw, bh in boxes]
        return sorted(found, key=lambda d: -d.width)

    def detect(self, gray: np.ndarray) -> Detection | None:
        """The first :meth:`candidates` box (the upright frontal face, else the first fallback's), or None."""
        found = self.candidates(gray)
        return found[0] if found else None
