"""`python -m epg.act` on a user's depth image: units, shapes, resampling and clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from epg.act import InputError, Window, main, read_depth, read_labels

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def scene(tmp_path):
    """A 60 x 80 depth image (table at 0.75 m) with a target box and a neighbour, and its label image."""
    depth = np.full((60, 80), 0.75, np.float32)
    labels = np.zeros((60, 80), np.uint8)
    depth[20:32, 30:40], labels[20:32, 30:40] = 0.71, 1
    depth[20:32, 41:50], labels[20:32, 41:50] = 0.72, 2
    np.save(tmp_path / "depth.npy", depth)
    cv2.imwrite(str(tmp_path / "depth.png"), np.round(depth * 1000).astype(np.uint16))
    cv2.imwrite(str(tmp_path / "labels.png"), labels)
    return tmp_path


def test_depth_in_metres_and_millimetres_read_the_same(scene):
    np.testing.assert_allclose(read_depth(scene / "depth.npy"), read_depth(scene / "depth.png"), atol=6e-4)


@pytest.mark.parametrize("make, message", [
    (lambda d: np.save(d / "bad.npy", np.full((8, 8), 750.0)), "millimetres"),
    (lambda d: np.save(d / "bad.npy", np.zeros((2, 8, 8))), "2-D"),
    (lambda d: cv2.imwrite(str(d / "bad.png"), np.zeros((8, 8), np.uint8)), "16-bit"),
])
def test_bad_depth_images_say_what_is_wrong(tmp_path, make, message):
    make(tmp_path)
    path = next(tmp_path.glob("bad.*"))
    with pytest.raises(InputError, match=message):
        read_depth(path)


def test_zero_depth_is_no_reading_and_heights_are_checked(tmp_path):
    d = np.full((8, 8), 0.7, np.float32)
    d[0, :] = 0.0  # a depth camera's missing readings
    np.save(tmp_path / "d.npy", d)
    assert np.isnan(read_depth(tmp_path / "d.npy")[0]).all() and np.isfinite(read_depth(tmp_path / "d.npy")[1:]).all()
    with pytest.raises(InputError, match="looks like depth"):
        read_depth(tmp_path / "d.npy", is_height=True)


def test_act_refuses_the_table_and_nets_of_another_size(scene, tiny_checkpoints, capsys):
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}}))
    base = ["--depth", str(scene / "depth.npy"), "--pixel-size-m", "0.005", "--labels", str(scene / "labels.png"),
            *nets]
    assert main([*base, "--target", "0", "--params", str(params)]) == 2
    assert "0 is the table" in capsys.readouterr().err
    params.write_text(yaml.safe_dump({"sim": {"image_size": 64}}))
    assert main([*base, "--target", "1", "--params", str(params)]) == 2
    assert "trained on 32 px images" in capsys.readouterr().err


def test_labels_must_match_the_depth_image(scene):
    with pytest.raises(InputError, match="differs from the depth image"):
        read_labels(scene / "labels.png", (10, 10))


@pytest.mark.parametrize("shape, f, where", [((300, 400), 0.64, (0.3, 0.6)), ((60, 80), 0.4, (0.3, 0.6)),
                                             ((100, 90), 1.6, (0.9, 0.05))])
def test_window_maps_back_to_the_users_pixels(shape, f, where):
    """A marked blob of the user's image, resampled and cut out around it, maps back onto itself (the window is
    cut from a larger image, padded in a smaller one, clamped at a corner)."""
    img = np.zeros(shape, np.uint8)
    r0, c0 = int(shape[0] * where[0]), int(shape[1] * where[1])
    img[r0:r0 + 8, c0:c0 + 8] = 1
    centre = ((r0 + 4) * f, (c0 + 4) * f)
    win = Window(shape, f, 32 if f < 1 else 64, centre)
    cut = win.crop(Window.resample(img, f, nearest=True))
    rows, cols = np.nonzero(cut)
    assert len(rows), "the blob must be inside the window"
    ur, uc = win.to_user(rows.mean(), cols.mean())
    assert ur == pytest.approx(r0 + 3.5, abs=0.6 / min(f, 1)) and uc == pytest.approx(c0 + 3.5, abs=0.6 / min(f, 1))


def test_act_prints_an_action_and_draws_it(scene, tiny_checkpoints, capsys):
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": {"tau": 0.99, "max": 5}}))
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    args = ["--depth", str(scene / "depth.png"), "--pixel-size-m", "0.005", "--labels", str(scene / "labels.png"),
            "--target", "1", "--params", str(params), "--picture", str(scene / "act.png"), *nets]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["action"] in ("grasp", "push") and 0 <= out["grasp_score"] <= 1
    assert 0 <= out["pixel"]["row"] < 60 and 0 <= out["pixel"]["col"] < 80
    if out["action"] == "grasp":  # a grasp's centre lies on the target's mask
        assert 19 <= out["pixel"]["row"] <= 32 and 29 <= out["pixel"]["col"] <= 40
    assert cv2.imread(str(scene / "act.png")).shape[0] == 32 * 4
    assert main([*args[:6], "--target", "9", *args[8:]]) == 2
    assert "ids present: [1, 2]" in capsys.readouterr().err


@pytest.mark.parametrize("pixel_size", [0.005, 0.02])  # the image smaller than the window (padded), larger (cut)
def test_a_grasp_lands_on_the_target_in_the_users_frame(scene, tiny_checkpoints, capsys, pixel_size):
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": {"tau": 0.0, "max": 5}}))  # always grasp
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    assert main(["--depth", str(scene / "depth.npy"), "--pixel-size-m", str(pixel_size), "--target-pixel", "25",
                 "34", "--labels", str(scene / "labels.png"), "--params", str(params), *nets]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["action"] == "grasp" and out["reason"] == "score >= tau" and out["target"] == 1
    row, col = out["pixel"]["row"], out["pixel"]["col"]
    tol = 0.5 * 0.0125 / pixel_size + 0.5  # half a net pixel, in the user's pixels
    assert 20 - tol <= row <= 31 + tol and 30 - tol <= col <= 39 + tol  # on the target's mask
    assert out["x"] == pytest.approx((col + 0.5 - 40) * pixel_size) and out["y"] == pytest.approx((30 - row - 0.5)
                                                                                                  * pixel_size)


def test_act_needs_the_runs_settings(scene, tiny_checkpoints, capsys):
    assert main(["--depth", str(scene / "depth.npy"), "--pixel-size-m", "0.005", "--target", "1", "--segment",
                 "--params", str(scene / "missing.yaml")]) == 2
    assert "missing.yaml: no such file" in capsys.readouterr().err


def test_act_runs_as_a_module_with_help():
    r = subprocess.run([sys.executable, "-m", "epg.act", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "--pixel-size-m" in r.stdout
