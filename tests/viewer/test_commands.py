"""``nodeflow view``: headless screenshots and movies, clear errors, no window without a display."""

from __future__ import annotations

import cv2

from nodeflow.cli import main


def test_screenshot_and_movie_offscreen(demo_run, tmp_path):
    shot = tmp_path / "shot.png"
    assert (
        main(
            [
                "view",
                str(demo_run),
                "--frame",
                "5",
                "--screenshot",
                str(shot),
                "--scalars",
                "displacement",
                "--panel-size",
                "240x200",
            ]
        )
        == 0
    )
    image = cv2.imread(str(shot))
    assert image is not None and image.std() > 30
    movie = tmp_path / "view.mp4"
    assert main(["view", str(demo_run), "--movie", str(movie), "--panel-size", "240x200"]) == 0
    assert int(cv2.VideoCapture(str(movie)).get(cv2.CAP_PROP_FRAME_COUNT)) == 8


def test_bad_requests_are_clear_errors(demo_run, tmp_path, capsys, monkeypatch):
    assert main(["view", str(tmp_path / "none"), "--screenshot", str(tmp_path / "x.png")]) != 0
    assert "no such run folder" in capsys.readouterr().err
    assert main(["view", str(demo_run), "--frame", "99", "--screenshot", str(tmp_path / "x.png")]) != 0
    assert "frames 0..7" in capsys.readouterr().err
    assert (
        main(["view", str(demo_run), "--scalars", "reprojection", "--screenshot", str(tmp_path / "x.png")])
        != 0
    )
    assert "no per-vertex 'reprojection'" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(demo_run)]) != 0
    err = capsys.readouterr().err
    assert "no display" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_a_folder_with_only_the_retarget_arrays_says_what_it_lacks(demo_run, tmp_path, capsys):
    import shutil

    only = tmp_path / "only"
    only.mkdir()
    shutil.copy(demo_run / "retarget.npz", only / "retarget.npz")
    assert main(["view", str(only), "--screenshot", str(tmp_path / "x.png")]) != 0
    assert "nothing to show" in capsys.readouterr().err
