"""``nodeflow target preview``: default and user targets drawn with numbered landmarks; bad files refused."""

from __future__ import annotations

import cv2

from nodeflow.cli import main


def test_previews_of_the_default_targets_are_pictures(tmp_path):
    for extra, name in (([], "cartoon.png"), (["--head"], "head.png")):
        assert main(["target", "preview", *extra, "-o", str(tmp_path / name)]) == 0
        image = cv2.imread(str(tmp_path / name))
        assert image is not None and image.std() > 20
        red = (image[:, :, 2] > 180) & (image[:, :, 1] < 80) & (image[:, :, 0] < 80)
        assert red.sum() > 44 * 5


def test_a_missing_mesh_or_map_is_a_clear_error(tmp_path, capsys):
    code = main(["target", "preview", "--mesh", str(tmp_path / "none.obj"), "--landmarks", "x.json",
                 "-o", str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert code != 0 and "none.obj" in err and "Traceback" not in err
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code = main(["target", "preview", "--mesh", str(tmp_path / "m.obj"), "-o", str(tmp_path / "p.png")])
    assert code != 0 and "landmark map" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()
