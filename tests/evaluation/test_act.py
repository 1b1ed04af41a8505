"""`python -m epg.act` on a user's depth image: units, shapes, resampling and clear errors."""

import json

import cv2
import numpy as np
import pytest
import yaml

from epg.act import InputError, Window, main, read_depth, read_labels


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


@pytest.fixture(autouse=True)
def _nets_built_once(monkeypatch):
    """Each checkpoint is rebuilt once per session, not on every `act` call (building the escnn nets is what takes
    the time; the loaded weights are the same). `act` loads them through epg.models.checkpoint.load_checkpoint."""
    from epg.models import checkpoint

    load = checkpoint.load_checkpoint

    def cached(path, train=False, map_location="cpu"):
        key = (str(path), train, str(map_location))
        if key not in _BUILT:
            _BUILT[key] = load(path, train, map_location)
        net, settings = _BUILT[key]
        return net.train(train), settings

    monkeypatch.setattr(checkpoint, "load_checkpoint", cached)


_BUILT: dict = {}
PUSH_DISTANCE_PX = 0.1 / 0.005  # sim.push_distance_m in the scene's 5 mm pixels


@pytest.mark.parametrize("push, action, reason", [({"tau": 0.99, "max": 0}, "grasp", "push limit"),
                                                  ({"tau": 1.0, "max": 5}, "push", "score < tau")])
def test_act_prints_an_action_and_draws_it(scene, tiny_checkpoints, capsys, push, action, reason):
    """push.max 0 forces a grasp, tau 1 a push (no score reaches it): each lands where it must in the user's image."""
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": push}))
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    args = ["--depth", str(scene / "depth.png"), "--pixel-size-m", "0.005", "--labels", str(scene / "labels.png"),
            "--target", "1", "--params", str(params), "--picture", str(scene / "act.png"), *nets]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["action"], out["reason"]) == (action, reason) and 0 <= out["grasp_score"] <= 1
    row, col, theta = out["pixel"]["row"], out["pixel"]["col"], out["theta"]
    assert out["x"] == pytest.approx((col + 0.5 - 40) * 0.005) and out["y"] == pytest.approx((30 - row - 0.5) * 0.005)
    labels = cv2.imread(str(scene / "labels.png"), cv2.IMREAD_UNCHANGED)
    if action == "grasp":  # the grasp's centre lies on the target's mask (rows 20-31, cols 30-39)
        assert 19 <= row <= 32 and 29 <= col <= 40
    else:  # a push starts on free table within push.reach_m of the target and its path runs into an object
        assert labels[round(row), round(col)] == 0
        assert np.hypot(row - 25.5, col - 34.5) <= 0.12 / 0.005 + 2.5  # reach, plus half a net pixel's slack
        t = np.linspace(0, PUSH_DISTANCE_PX, 41)
        path_r, path_c = np.round(row - t * np.sin(theta)).astype(int), np.round(col + t * np.cos(theta)).astype(int)
        inside = (path_r >= 0) & (path_r < 60) & (path_c >= 0) & (path_c < 80)
        assert (labels[path_r[inside], path_c[inside]] > 0).any()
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


def test_act_runs_as_a_module_with_help(python):
    r = python("-m", "epg.act", "--help")
    assert r.returncode == 0 and "--pixel-size-m" in r.stdout


@pytest.fixture()
def coarse_scene(tmp_path):
    """A 64 x 64 depth image at the nets' own pixel size (12.5 mm): two boxes of different heights, apart."""
    depth = np.full((64, 64), 0.75, np.float32)
    depth[20:31, 20:31] = 0.71
    depth[20:31, 35:46] = 0.72
    np.save(tmp_path / "depth.npy", depth)
    np.save(tmp_path / "height.npy", 0.75 - depth)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": {"tau": 0.0,
                                                                                               "max": 5}}))
    return tmp_path


def _act(capsys, *args) -> tuple[int, dict | str]:
    rc = main(list(args))
    captured = capsys.readouterr()
    return rc, json.loads(captured.out) if rc == 0 else captured.err


def test_segment_with_a_target_pixel_and_save_the_labels(coarse_scene, tiny_checkpoints, capsys):
    """--segment finds the two boxes, --target-pixel picks the one under the pixel, --save-labels writes the label
    image that was used (at the nets' pixel size) and the grasp lands on that box."""
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    saved = coarse_scene / "used.png"
    for pixel, box_cols in (((25, 25), (20, 30)), ((25, 40), (35, 45))):
        rc, out = _act(capsys, "--depth", str(coarse_scene / "depth.npy"), "--pixel-size-m", "0.0125", "--segment",
                       "--target-pixel", *map(str, pixel), "--save-labels", str(saved), "--params",
                       str(coarse_scene / "params.yaml"), *nets)
        assert rc == 0, out
        used = cv2.imread(str(saved), cv2.IMREAD_UNCHANGED)
        assert used.shape == (64, 64) and used.dtype == np.uint8 and out["masks"] == 2
        assert sorted(np.unique(used[used > 0])) == sorted({int(used[25, 25]), int(used[25, 40])})  # one per box
        assert out["target"] == used[pixel] > 0 and (used[20:31, box_cols[0]:box_cols[1] + 1] == out["target"]).all()
        assert out["action"] == "grasp" and 20 <= out["pixel"]["row"] <= 30
        assert box_cols[0] <= out["pixel"]["col"] <= box_cols[1]


def test_height_input_gives_the_same_action_as_the_depth_it_came_from(coarse_scene, tiny_checkpoints, capsys):
    nets = [f"--{k}={v}" for k, v in tiny_checkpoints.items()]
    labels = np.zeros((64, 64), np.uint8)
    labels[20:31, 20:31], labels[20:31, 35:46] = 1, 2
    np.save(coarse_scene / "labels.npy", labels)
    common = ["--pixel-size-m", "0.0125", "--labels", str(coarse_scene / "labels.npy"), "--target", "2",
              "--params", str(coarse_scene / "params.yaml"), *nets]
    rc, from_depth = _act(capsys, "--depth", str(coarse_scene / "depth.npy"), *common)
    assert rc == 0, from_depth
    rc, from_height = _act(capsys, "--depth", str(coarse_scene / "height.npy"), "--height", *common)
    assert rc == 0 and from_height == from_depth
    assert 20 <= from_height["pixel"]["row"] <= 30 and 35 <= from_height["pixel"]["col"] <= 45
    # heights read as depth: the table (0) is "no reading", the boxes' tops the farthest surface: nothing to grasp
    rc, err = _act(capsys, "--depth", str(coarse_scene / "depth.npy"), "--height", *common)
    assert rc == 2 and "looks like depth" in err


@pytest.mark.parametrize("change, message", [
    (("--pixel-size-m", "2"), "--pixel-size-m 2.0: expected metres per pixel"),
    (("--pushnet", "/no/such/pushnet.pt"), "--pushnet /no/such/pushnet.pt: no checkpoint"),
    (("--target-pixel", "60", "5"), "--target-pixel 60 5: outside the (60, 80) image"),
    (("--target-pixel", "5", "5"), "--target-pixel 5 5: on the table"),
    (("--depth", "missing.npy"), "missing.npy: no such file"),
    (("--labels", "missing.png"), "missing.png: no such file"),
])
def test_act_names_each_bad_input(scene, tiny_checkpoints, capsys, change, message):
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}}))
    opts = {"--depth": [str(scene / "depth.npy")], "--pixel-size-m": ["0.005"], "--labels": [str(scene / "labels.png")],
            "--target": ["1"], "--params": [str(params)], **{f"--{k}": [v] for k, v in tiny_checkpoints.items()}}
    name, *values = change
    if name == "--target-pixel":
        del opts["--target"]
    opts[name] = [str(scene / v) if v.startswith("missing") else v for v in values]
    assert main([a for k, v in opts.items() for a in (k, *v)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"epg.act: error: {name} ") and message in err


@pytest.mark.parametrize("make, is_height, message", [
    (lambda d: np.save(d / "bad.npy", np.full((8, 8), np.nan)), False, "no finite values"),
    (lambda d: cv2.imwrite(str(d / "bad.png"), np.zeros((8, 8), np.uint16)), False, "no valid readings"),
    (lambda d: np.save(d / "bad.npy", np.full((8, 8), -0.05)), True, "values down to -0.050"),
    (lambda d: (d / "bad.jpg").write_bytes(b"not an image"), False, "use a .npy"),
])
def test_more_bad_depth_images_say_what_is_wrong(tmp_path, make, is_height, message):
    make(tmp_path)
    with pytest.raises(InputError, match=message):
        read_depth(next(tmp_path.glob("bad.*")), is_height=is_height)


@pytest.mark.parametrize("labels, message", [
    (np.zeros((8, 8, 3), np.uint8), "expected a 2-D integer image"),
    (np.zeros((8, 8), np.float32), "expected integer ids, got float32"),
    (np.full((8, 8), 300, np.int32), r"ids must be in 0..255 \(got 300..300\)"),
])
def test_bad_label_images_say_what_is_wrong(tmp_path, labels, message):
    np.save(tmp_path / "labels.npy", labels)
    with pytest.raises(InputError, match=message):
        read_labels(tmp_path / "labels.npy", (8, 8))


def test_act_grasps_at_the_threshold_calibrated_into_the_critic_checkpoint(scene, tiny_checkpoints, capsys, tmp_path):
    """push.tau is a chance of success; a fine-tuned CriticNet's checkpoint holds the score train_push calibrated
    to it, and that score decides: threshold 0 grasps at once even with push.tau 1 (which alone would push)."""
    import shutil

    from pipeline.train_push import add_to_checkpoint

    critic = tmp_path / "critic_calibrated.pt"
    shutil.copy(tiny_checkpoints["criticnet"], critic)
    add_to_checkpoint(str(critic), threshold=0.0, calibration={"tau": 1.0})
    params = scene / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": {"tau": 1.0, "max": 5}}))
    nets = [f"--{k}={v}" for k, v in {**tiny_checkpoints, "criticnet": str(critic)}.items()]
    args = ["--depth", str(scene / "depth.png"), "--pixel-size-m", "0.005", "--labels", str(scene / "labels.png"),
            "--target", "1", "--params", str(params), *nets]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["action"] == "grasp" and out["settings"]["tau"] == 0.0 and out["settings"]["push_tau"] == 1.0
