"""The grasp store: round trip, validation with clear errors, determinism, and resume after a real SIGKILL."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
import zarr

from epg.data.store import GraspStore, StoreError

ROOT = Path(__file__).resolve().parents[2]
SMALL = {"profile": "default",
         "sim": {"image_size": 32, "primitive_fraction": 0.5},
         "collect": {"n_scenes": 4, "min_objects": 2, "max_objects": 4, "grasps_per_mask": 6,
                     "observations_per_scene": 2, "commit_every": 1, "workers": 1, "seed": 3}}


def _collect_args(tmp_path: Path, name: str, overrides: dict | None, out: str) -> list[str]:
    params = {k: dict(v) if isinstance(v, dict) else v for k, v in SMALL.items()}
    for sec, vals in (overrides or {}).items():
        params.setdefault(sec, {}).update(vals)
    pfile = tmp_path / f"{name}.yaml"
    pfile.write_text(yaml.safe_dump(params))
    return ["--params", str(pfile), "--out", out, "--report", str(tmp_path / name), "--no-mlflow"]


def _collect(python, tmp_path: Path, name: str, overrides: dict | None = None, out: str | None = None):
    """`python -m pipeline.collect` to its end (a process of its own: the ``python`` fixture)."""
    out = out or str(tmp_path / f"{name}.zarr")
    r = python("-m", "pipeline.collect", *_collect_args(tmp_path, name, overrides, out))
    assert r.returncode == 0, r.stderr[-3000:]
    return out if "://" in out else Path(out)


def _start_collect(tmp_path: Path, name: str, overrides: dict | None = None) -> subprocess.Popen:
    """`python -m pipeline.collect` started in a fresh interpreter, to be killed by the test."""
    cmd = [sys.executable, "-m", "pipeline.collect", *_collect_args(tmp_path, name, overrides,
                                                                     str(tmp_path / f"{name}.zarr"))]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The store that the others must equal, collected by a fresh interpreter (not forked from the ``python``
    fixture's server, like the runs compared with it): its own hash seed and global random states."""
    folder = tmp_path_factory.mktemp("ref")
    r = subprocess.run([sys.executable, "-m", "pipeline.collect", *_collect_args(folder, "ref", None,
                                                                                 str(folder / "ref.zarr"))],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return folder / "ref.zarr"


ARRAYS = ["obs/height", "obs/label", "obs/objects", "obs/scene", "obs/step", "obs/seed", "obs/n_objects",
          "grasp/obs", "grasp/target", "grasp/pose", "grasp/index", "grasp/label", "grasp/lifted", "grasp/reason"]


def test_store_round_trip_is_consistent(reference):
    s = GraspStore(reference)
    assert s.n_obs >= 4 and s.n_grasps > 0 and s.committed["scenes"] == 4
    height, label = s.load("obs/height"), s.load("obs/label")
    assert height.shape == (s.n_obs, 32, 32) and height.dtype == np.float32 and label.dtype == np.uint8
    # every grasp's target is an object visible in the observation it was tried on
    obs, target = s.load("grasp/obs"), s.load("grasp/target")
    assert all((label[o] == t).any() for o, t in zip(obs, target, strict=False))
    # stored action indices agree with the stored poses
    from epg.action_space import ActionSpace

    space = ActionSpace(image_size=32, workspace_m=0.4)
    pose, index = s.load("grasp/pose"), s.load("grasp/index")
    k, r, c = space.grasp_pose_to_index(pose[:, 0], pose[:, 1], pose[:, 2])
    assert (k == index[:, 0]).all() and (r == index[:, 1]).all() and (c == index[:, 2]).all()
    # success means the target itself was lifted
    lab, lifted = s.load("grasp/label"), s.load("grasp/lifted")
    assert ((lab == 1) == (lifted == target)).all()
    names = [s.object_names[i] for i in s.load("obs/objects")[0] if i >= 0]
    assert len(names) == s.load("obs/n_objects")[0] and all(n in s.object_names for n in names)


def test_same_settings_give_identical_arrays_whatever_the_workers(reference, tmp_path, python):
    again = _collect(python, tmp_path, "again", {"collect": {"workers": 2, "commit_every": 3}})
    a, b = zarr.open_group(str(reference), mode="r"), zarr.open_group(str(again), mode="r")
    for name in ARRAYS:
        assert np.array_equal(a[name][:], b[name][:]), name


def _tree_md5(path: Path) -> dict:
    """{relative path: md5 of the bytes} of every file: equal maps mean an equal DVC directory hash (DVC hashes
    a directory from exactly these pairs)."""
    import hashlib

    return {p.relative_to(path).as_posix(): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(path.rglob("*")) if p.is_file()}


def test_same_settings_give_a_byte_identical_store(reference, tmp_path, python):
    """No run timing or other clock-dependent value in the store: the same settings, the same DVC hash."""
    again = _collect(python, tmp_path, "same")
    assert _tree_md5(again) == _tree_md5(reference)
    assert not any("wall" in k for k in zarr.open_group(str(again), mode="r").attrs)


def test_killed_collection_resumes_without_losing_or_repeating_a_scene(reference, tmp_path, python):
    proc = _start_collect(tmp_path, "killed")
    path = tmp_path / "killed.zarr"
    deadline = time.time() + 120
    while time.time() < deadline:  # kill it once at least one scene is committed and before it finishes
        try:
            committed = zarr.open_group(str(path), mode="r").attrs["committed"]["scenes"]
        except Exception:
            committed = 0
        if committed >= 1 or proc.poll() is not None:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    attrs = dict(zarr.open_group(str(path), mode="r").attrs)
    assert attrs["complete"] is False, "the run finished before it could be killed: make the test scene larger"
    kept = attrs["committed"]
    assert kept["scenes"] >= 1
    _collect(python, tmp_path, "killed")  # rerun: resumes
    # it resumed at the killed run's commit (a rerun that threw the store away and started over says 0)
    assert json.loads((tmp_path / "killed" / "metrics.json").read_text())["resumed_at_scene"] == kept["scenes"]
    a, b = zarr.open_group(str(reference), mode="r"), zarr.open_group(str(path), mode="r")
    assert b.attrs["committed"] == a.attrs["committed"]
    for name in ARRAYS:
        assert np.array_equal(a[name][:], b[name][:]), name


def test_ray_gives_the_pools_store_even_when_a_worker_is_killed_mid_collection(reference, tmp_path, busy_ray_worker):
    """Collection on a local Ray of 2 CPUs, one of its workers SIGKILLed inside a scene: Ray reruns that scene and
    the store is byte-identical to the pool's (so DVC's hash is the same)."""
    proc = _start_collect(tmp_path, "ray", {"collect": {"workers": 2}, "executor": {"kind": "ray"}})
    killed, deadline = None, time.time() + 120
    while killed is None and proc.poll() is None and time.time() < deadline:
        p = busy_ray_worker(proc.pid)  # a worker of this collection's own Ray, inside a scene
        if p is not None:
            os.kill(p.pid, signal.SIGKILL)
            killed = p.pid
        time.sleep(0.02)
    assert proc.wait(timeout=300) == 0
    assert killed is not None, "the collection finished before a Ray worker could be killed"
    assert _tree_md5(tmp_path / "ray.zarr") == _tree_md5(reference)


def test_a_store_url_holds_the_same_store_and_trains_like_a_path(reference, tmp_path, python):
    """Any fsspec/Zarr URL works where a path does (here a local file:// URL; s3:// and gs:// the same way)."""
    from epg.train.datamodule import GraspDataModule
    from epg.train.settings import TrainSettings

    url = (tmp_path / "url.zarr").resolve().as_uri()
    assert url.startswith("file://")
    _collect(python, tmp_path, "url", out=url)
    assert _tree_md5(tmp_path / "url.zarr") == _tree_md5(reference)
    s = GraspStore(url)
    assert s.n_grasps == GraspStore(reference).n_grasps and np.array_equal(s.load("grasp/pose"),
                                                                            GraspStore(reference).load("grasp/pose"))
    ts = TrainSettings(steps_per_epoch=2, batch_size=2, crop_px=16, val_fraction=0.3)
    by_url, by_path = GraspDataModule(url, ts, "critic", False), GraspDataModule(reference, ts, "critic", False)
    for a, b in zip(next(iter(by_url.train_dataloader())), next(iter(by_path.train_dataloader())), strict=True):
        assert np.array_equal(a.numpy(), b.numpy())
    with pytest.raises(StoreError, match="no grasp store here"):
        GraspStore((tmp_path / "nothing.zarr").resolve().as_uri())


def test_reader_names_the_array_of_a_truncated_store(reference, tmp_path):
    import shutil

    bad = tmp_path / "bad.zarr"
    shutil.copytree(reference, bad)
    arr = zarr.open_array(str(bad / "grasp" / "label"), mode="r+")
    arr.resize((arr.shape[0] - 3,))
    with pytest.raises(StoreError, match="grasp/label"):
        GraspStore(bad)


def test_reader_rejects_missing_wrong_schema_and_unfinished_stores(reference, tmp_path):
    import shutil

    with pytest.raises(StoreError, match="no grasp store"):
        GraspStore(tmp_path / "nothing.zarr")
    wrong = tmp_path / "wrong.zarr"
    shutil.copytree(reference, wrong)
    g = zarr.open_group(str(wrong), mode="r+")
    g.attrs["schema_version"] = 99
    with pytest.raises(StoreError, match="schema version 99"):
        GraspStore(wrong)
    g.attrs["schema_version"] = 1
    g.attrs["complete"] = False
    with pytest.raises(StoreError, match="did not finish"):
        GraspStore(wrong)
    shutil.rmtree(wrong / "obs" / "label")
    g.attrs["complete"] = True
    with pytest.raises(StoreError, match="obs/label"):
        GraspStore(wrong)


def test_bad_settings_name_the_key(tmp_path, python):
    pfile = tmp_path / "bad.yaml"
    pfile.write_text(yaml.safe_dump({"collect": {"grasps_per_mask": "many"}}))
    r = python("-m", "pipeline.collect", "--params", str(pfile), "--out", str(tmp_path / "x.zarr"), "--no-mlflow")
    assert r.returncode != 0 and "collect.grasps_per_mask must be an integer" in r.stderr
    pfile.write_text(yaml.safe_dump({"collect": {"n_scene": 3}}))
    r = python("-m", "pipeline.collect", "--params", str(pfile), "--out", str(tmp_path / "x.zarr"), "--no-mlflow")
    assert r.returncode != 0 and "unknown key(s) ['n_scene']" in r.stderr


def _copy(reference, tmp_path, name):
    import shutil

    shutil.copytree(reference, tmp_path / f"{name}.zarr")
    return tmp_path / f"{name}.zarr"


def _resumed_at(tmp_path, name) -> int:
    return json.loads((tmp_path / name / "metrics.json").read_text())["resumed_at_scene"]


def test_a_store_of_other_settings_or_other_code_is_discarded_and_recollected(reference, tmp_path, python):
    """The same settings resume; other settings, or the same settings written by other collection code (another
    code_sha256 in the settings), throw the store away: the stage collects it again from scene 0."""
    from epg.data.store import GraspStoreWriter
    from pipeline.collect import code_fingerprint

    ref = GraspStore(reference)
    settings, names = dict(ref.settings), ref.object_names
    assert settings["code_sha256"] == code_fingerprint()  # the stage fingerprints its code into the settings

    same = GraspStoreWriter(_copy(reference, tmp_path, "same"), settings, 32, 0.0125, False, names)
    assert same.resumed and same.committed == ref.committed
    other = {**settings, "collect": {**settings["collect"], "grasps_per_mask": 5}}
    fresh = GraspStoreWriter(_copy(reference, tmp_path, "other"), other, 32, 0.0125, False, names)
    assert not fresh.resumed and fresh.committed == {"scenes": 0, "observations": 0, "grasps": 0}
    assert fresh.root["grasp/label"].shape == (0,) and fresh.root.attrs["settings"] == other

    other_code = _copy(reference, tmp_path, "code")
    g = zarr.open_group(str(other_code), mode="r+")
    old = {**settings, "code_sha256": "0" * 16}
    g.attrs.update(settings=old, fingerprint=json.dumps(old, sort_keys=True))
    _collect(python, tmp_path, "code")
    assert _resumed_at(tmp_path, "code") == 0 and _tree_md5(other_code) == _tree_md5(reference)


def test_a_store_url_that_cannot_be_opened_is_reported_and_never_deleted(reference, tmp_path, monkeypatch):
    """A network or credentials error on a store URL must not delete the store; a local folder that is not a
    readable store is started over."""
    from epg.data.location import StoreLocation
    from epg.data.store import GraspStoreWriter

    opened = StoreLocation.open_group

    def unreachable(self, mode):
        if mode == "r+":
            raise OSError("connection reset by peer")
        return opened(self, mode)

    monkeypatch.setattr(StoreLocation, "open_group", unreachable)
    store = _copy(reference, tmp_path, "remote")
    before = _tree_md5(store)
    settings = dict(GraspStore(reference).settings)
    with pytest.raises(StoreError, match="connection reset by peer.*nothing was deleted"):
        GraspStoreWriter(store.resolve().as_uri(), settings, 32, 0.0125, False, GraspStore(reference).object_names)
    assert _tree_md5(store) == before
    local = GraspStoreWriter(store, settings, 32, 0.0125, False, GraspStore(reference).object_names)
    assert not local.resumed and local.committed["scenes"] == 0  # a local path: started over


def test_reader_rejects_another_kind_a_wrong_dtype_and_a_bad_index(reference, tmp_path):
    bad = _copy(reference, tmp_path, "kind")
    zarr.open_group(str(bad), mode="r+").attrs["kind"] = "some-other-store"
    with pytest.raises(StoreError, match="not an EPG grasp store.*some-other-store"):
        GraspStore(bad)

    bad = _copy(reference, tmp_path, "dtype")
    g = zarr.open_group(str(bad), mode="r+")
    label = g["grasp/label"][:]
    g.create_array("grasp/label", shape=label.shape, dtype="int32", overwrite=True)[:] = label
    with pytest.raises(StoreError, match="grasp/label has dtype int32, expected uint8"):
        GraspStore(bad)

    bad = _copy(reference, tmp_path, "index")
    g = zarr.open_group(str(bad), mode="r+")
    obs = g["grasp/obs"][:]
    obs[-1] = g.attrs["committed"]["observations"]  # one past the last observation
    g["grasp/obs"][:] = obs
    with pytest.raises(StoreError, match="grasp/obs points outside obs"):
        GraspStore(bad)
    obs[-1] = -1
    g["grasp/obs"][:] = obs
    with pytest.raises(StoreError, match="grasp/obs points outside obs"):
        GraspStore(bad)
