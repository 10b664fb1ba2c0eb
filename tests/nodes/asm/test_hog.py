import cv2
import numpy as np
import pytest
from nodeflow_capture.asm.hog import landmark_hog


def explicit_hog(image: np.ndarray, points: np.ndarray, angle: float, cell: int, cells: int,
                 bins: int = 8) -> np.ndarray:
    """The descriptor written out pixel by pixel: grid samples, central differences, two votes."""
    side = cell * cells
    t = np.arange(side + 2, dtype=np.float32) - np.float32((side + 1) / 2)
    c, s = np.float32(np.cos(angle)), np.float32(np.sin(angle))
    out = np.zeros((len(points), cells * cells * bins))
    for p, (x, y) in enumerate(points.astype(np.float32)):
        u, v = np.meshgrid(t, t)
        grid = cv2.remap(image, x + (c * u - s * v), y + (s * u + c * v), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
        for row in range(1, side + 1):
            for col in range(1, side + 1):
                gu = np.float32(grid[row, col + 1] - grid[row, col - 1])
                gv = np.float32(grid[row + 1, col] - grid[row - 1, col])
                mag, theta = cv2.cartToPolar(np.array([[gu]]), np.array([[gv]]))
                pos = float(theta[0, 0]) * bins / (2 * np.pi)
                low = int(np.floor(pos))
                share = pos - low
                first = (((row - 1) // cell) * cells + (col - 1) // cell) * bins
                out[p, first + low % bins] += (1 - share) * float(mag[0, 0])
                out[p, first + (low + 1) % bins] += share * float(mag[0, 0])
    out /= np.linalg.norm(out, axis=1, keepdims=True) + 1e-6
    out = np.minimum(out, 0.2)
    return out / (np.linalg.norm(out, axis=1, keepdims=True) + 1e-6)


@pytest.mark.parametrize(("cell", "angle"), [(3, 0.0), (4, 0.4), (3, -1.2)])
def test_descriptor_is_the_explicit_one(cell: int, angle: float) -> None:
    rng = np.random.default_rng(cell)
    image = cv2.GaussianBlur(rng.uniform(0, 255, (80, 90)).astype(np.float32), (0, 0), 1.5)
    points = np.array([[40.3, 35.7], [20.0, 60.5], [3.0, 2.0]])  # the last one's grid leaves the image
    got = landmark_hog(image, points, angle, cell, cells=3)
    assert got.shape == (3, 72) and got.dtype == np.float32
    np.testing.assert_allclose(got, explicit_hog(image, points, angle, cell, cells=3), atol=1e-5)


def test_turning_the_face_and_the_grid_together_keeps_the_descriptor() -> None:
    rng = np.random.default_rng(0)
    image = cv2.GaussianBlur(rng.uniform(0, 255, (121, 121)).astype(np.float32), (0, 0), 2.0)
    turn = np.pi / 2  # a quarter turn about the centre moves pixels exactly
    turned = np.ascontiguousarray(np.rot90(image, k=-1))
    centre = np.array([[60.0, 60.0]])
    np.testing.assert_allclose(landmark_hog(turned, centre, turn, 4), landmark_hog(image, centre, 0.0, 4),
                               atol=2e-3)
