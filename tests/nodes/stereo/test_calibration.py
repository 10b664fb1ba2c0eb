"""Stereo calibration: a rendered rig's baseline within 0.5 %; the YAML read back; bad files refused."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nodeflow.cli import main
from nodes.errors import InputError
from nodes.stereo.calibration import StereoCalibration
from nodes.stereo.chessboard import render_board

K = np.array([[800.0, 0, 319.5], [0, 800.0, 239.5], [0, 0, 1]])
RIG_R = Rotation.from_euler("y", 2.0, degrees=True).as_matrix()
RIG_T = np.array([-80.0, 0.4, 1.0])
PATTERN, SQUARE = (9, 6), 25.0


@pytest.fixture(scope="module")
def board_pairs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("boards")
    rng = np.random.default_rng(0)
    for k in range(12):
        rot = Rotation.from_euler("xyz", rng.uniform(-25, 25, 3), degrees=True).as_matrix()
        centre = np.array([rng.uniform(-60, 60), rng.uniform(-40, 40), rng.uniform(550, 800)])
        t = centre - rot @ np.array([4 * SQUARE, 2.5 * SQUARE, 0])
        for name, (r, tt) in (("left", (rot, t)), ("right", (RIG_R @ rot, RIG_R @ t + RIG_T))):
            image = render_board(K, r, tt, (640, 480), PATTERN, SQUARE)
            noisy = np.clip(image + rng.normal(0, 2, image.shape), 0, 255).astype(np.uint8)
            cv2.imwrite(str(folder / f"{name}_{k:02d}.png"), noisy)
    cv2.imwrite(str(folder / "left_99.png"), np.full((480, 640), 90, np.uint8))
    cv2.imwrite(str(folder / "right_99.png"), np.full((480, 640), 90, np.uint8))
    return folder


def test_calibrating_rendered_pairs_recovers_the_baseline(board_pairs, tmp_path, capsys):
    out = tmp_path / "calibration.yaml"
    code = main(
        [
            "calibrate",
            str(board_pairs / "left_*.png"),
            str(board_pairs / "right_*.png"),
            "--board",
            "9x6",
            "--square",
            "25",
            "-o",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "12 pairs used, 1 skipped" in printed and "left_99.png" in printed
    calibration = StereoCalibration.load(out)
    assert abs(calibration.baseline_mm / np.linalg.norm(RIG_T) - 1) < 0.005
    assert calibration.rms < 0.2 and calibration.image_size == (640, 480)
    np.testing.assert_allclose(calibration.R, RIG_R, atol=2e-3)
    np.testing.assert_allclose(calibration.K1[:2, :2], K[:2, :2], rtol=0.01)
    text = out.read_text()
    assert all(key in text for key in ("K1", "D1", "K2", "D2", "R:", "T:", "P1", "P2", "image_size"))


def test_save_and_load_round_trip_and_size_check(tmp_path):
    calibration = StereoCalibration(K, np.zeros(5), K, np.zeros(5), RIG_R, RIG_T, (640, 480), 0.1)
    calibration.save(tmp_path / "c.yaml")
    back = StereoCalibration.load(tmp_path / "c.yaml")
    np.testing.assert_allclose(back.p2, calibration.p2)
    back.check_size((640, 480), "src")
    with pytest.raises(InputError, match="frames are 320x240 but the calibration is for 640x480"):
        back.check_size((320, 240), "src")


def test_malformed_calibration_files_are_refused_clearly(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        StereoCalibration.load(tmp_path / "none.yaml")
    (tmp_path / "junk.yaml").write_text("this: is: not: opencv\n")
    with pytest.raises(InputError, match=r"junk\.yaml"):
        StereoCalibration.load(tmp_path / "junk.yaml")
    fs = cv2.FileStorage(str(tmp_path / "partial.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("K1", K)
    fs.release()
    with pytest.raises(InputError, match="'D1' is missing"):
        StereoCalibration.load(tmp_path / "partial.yaml")
    fs = cv2.FileStorage(str(tmp_path / "bad_r.yaml"), cv2.FILE_STORAGE_WRITE)
    for name, value in (
        ("K1", K),
        ("D1", np.zeros(5)),
        ("K2", K),
        ("D2", np.zeros(5)),
        ("R", 2 * np.eye(3)),
        ("T", RIG_T),
        ("image_size", np.array([[640, 480]])),
    ):
        fs.write(name, value)
    fs.release()
    with pytest.raises(InputError, match="not a rotation"):
        StereoCalibration.load(tmp_path / "bad_r.yaml")


def test_too_few_boards_is_a_clear_error(tmp_path, capsys):
    for k in range(3):
        for side in ("left", "right"):
            cv2.imwrite(str(tmp_path / f"{side}_{k}.png"), np.full((120, 160), 100, np.uint8))
    code = main(
        [
            "calibrate",
            str(tmp_path / "left_*.png"),
            str(tmp_path / "right_*.png"),
            "-o",
            str(tmp_path / "c.yaml"),
        ]
    )
    assert code != 0 and "only 0 pairs" in capsys.readouterr().err
