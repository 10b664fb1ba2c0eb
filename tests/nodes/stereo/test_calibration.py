"""Stereo calibration: a rendered rig's baseline within 0.5 %; the YAML read back; bad files refused."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.stereo.chessboard import render_board
from scipy.spatial.transform import Rotation

from nodeflow.cli import main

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


def _write(path, entries, size_as=None):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for name, value in entries.items():
        fs.write(name, value)
    if size_as == "sequence":
        fs.startWriteStruct("image_size", cv2.FileNode_SEQ)
        for v in (640, 480):
            fs.write("", v)
        fs.endWriteStruct()
    elif size_as == "width_height":
        fs.write("image_width", 640)
        fs.write("image_height", 480)
    fs.release()
    return path


RIG = {"K1": K, "D1": np.zeros(5), "K2": K, "D2": np.zeros(5), "R": RIG_R, "T": RIG_T.reshape(3, 1)}


@pytest.mark.parametrize("size_as", ["sequence", "width_height"])
def test_image_sizes_as_opencv_writes_them_are_read(tmp_path, size_as):
    calibration = StereoCalibration.load(_write(tmp_path / "c.yaml", RIG, size_as))
    assert calibration.image_size == (640, 480) and calibration.baseline_mm == pytest.approx(80.0, abs=0.1)


def test_opencv_stereo_sample_naming_with_separate_extrinsics(tmp_path):
    _write(tmp_path / "intrinsics.yml", {"M1": K, "D1": np.zeros((1, 5)), "M2": K, "D2": np.zeros((1, 5))})
    _write(tmp_path / "extrinsics.yml", {"R": RIG_R, "T": RIG_T.reshape(3, 1)})
    calibration = StereoCalibration.load(tmp_path / "intrinsics.yml")
    np.testing.assert_allclose(calibration.K2, K)
    np.testing.assert_allclose(calibration.T, RIG_T)
    assert calibration.image_size is None
    assert calibration.sized((640, 480), "left").image_size == (640, 480)
    sized = calibration.sized((640, 480), "left")
    with pytest.raises(InputError, match="frames are 320x240 but the calibration is for 640x480"):
        sized.sized((320, 240), "left")


BAD_FILES = [
    ("empty", None, "the file is empty"),
    ("truncated", None, "not a readable OpenCV FileStorage file|'D2' is not a matrix of numbers"),
    ("mono", {"camera_matrix": K, "distortion_coefficients": np.zeros(5)}, "a single camera's calibration"),
    ("k_size", RIG | {"K1": np.eye(2)}, "'K1' is 2x2, not 3x3"),
    ("k_zero", RIG | {"K2": np.zeros((3, 3))}, "'K2' is not a camera matrix"),
    ("t_zero", RIG | {"T": np.zeros((3, 1))}, "'T' is zero"),
    ("t_size", RIG | {"T": np.zeros((2, 1)) + 1}, "'T' has 2 values, not 3"),
    ("no_r", {k: v for k, v in RIG.items() if k != "R"}, "'R' is missing"),
]


@pytest.mark.parametrize(("name", "entries", "message"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_every_malformed_calibration_names_the_key_and_the_problem(tmp_path, name, entries, message):
    path = tmp_path / f"{name}.yaml"
    if name == "empty":
        path.write_text("")
    elif name == "truncated":
        full = _write(tmp_path / "full.yaml", RIG, "sequence").read_text()
        path.write_text(full[: len(full) // 2])
    else:
        _write(path, entries, "sequence")
    with pytest.raises(InputError, match=message) as info:
        StereoCalibration.load(path)
    assert str(path) in str(info.value) and "cv2" not in str(info.value)
