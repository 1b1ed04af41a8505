"""epg-relock writes a dvc.lock that DVC itself would write: every stage's params spelled out in full."""

from __future__ import annotations

import yaml

from epg.tools.relock import relock


def test_stages_that_share_a_params_section_get_it_written_out_each(tmp_path):
    """Two stages reading the same section: the lock must spell it out under each (a shared object had been dumped
    as a YAML anchor and alias, ``&id001`` / ``*id001``, which DVC would rewrite on its next run)."""
    from dvc.utils.serialize import dump_yaml

    (tmp_path / "params.yaml").write_text("sim:\n  image_size: 128\n  rest_tol_m: 0.0005\n")
    stage = {"cmd": "python -m x", "params": ["sim"], "outs": ["out"]}
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"a": stage, "b": {**stage, "outs": ["out2"]}}}))
    old = {"schema": "2.0", "stages": {
        "a": {"cmd": "python -m x", "outs": [{"path": "out", "md5": "0" * 32, "size": 1}]},
        "b": {"cmd": "python -m x", "outs": [{"path": "out2", "md5": "1" * 32, "size": 1}]}}}
    (tmp_path / "dvc.lock").write_text(yaml.safe_dump(old))
    lock = relock(tmp_path / "dvc.lock", tmp_path / "dvc.yaml", tmp_path / "params.yaml")
    dump_yaml(tmp_path / "new.lock", lock)
    text = (tmp_path / "new.lock").read_text()
    assert "&" not in text and "*" not in text, text
    written = yaml.safe_load(text)["stages"]
    for name, out in (("a", "out"), ("b", "out2")):
        assert written[name]["params"]["params.yaml"]["sim"] == {"image_size": 128, "rest_tol_m": 0.0005}
        assert written[name]["outs"][0]["path"] == out


def test_the_lock_check_names_each_stage_whose_code_params_or_command_changed(tmp_path):
    """``epg-relock --check`` (CI): a lock written for the current files is current; then a changed code dep, a
    changed param and a changed command each make their stage stale, and nothing else."""
    from dvc.utils.serialize import dump_yaml

    from epg.tools.relock import stale_stages

    (tmp_path / "params.yaml").write_text("sim:\n  image_size: 128\npush:\n  steps: 900\n")
    stages = {"a": {"cmd": "python -m x", "deps": ["epg/settings.py"], "params": ["sim.image_size"], "outs": ["o"]},
              "b": {"cmd": "python -m y", "deps": ["epg/devices.py"], "params": ["push.steps"], "outs": ["o2"]}}
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    outs = {"a": [{"path": "o", "md5": "0" * 32, "size": 1}], "b": [{"path": "o2", "md5": "1" * 32, "size": 1}]}
    (tmp_path / "dvc.lock").write_text(yaml.safe_dump({"schema": "2.0", "stages": {
        n: {"cmd": s["cmd"], "outs": outs[n]} for n, s in stages.items()}}))
    paths = (tmp_path / "dvc.lock", tmp_path / "dvc.yaml", tmp_path / "params.yaml")
    dump_yaml(paths[0], relock(*paths))
    assert stale_stages(*paths) == {}
    lock = yaml.safe_load(paths[0].read_text())
    lock["stages"]["a"]["deps"][0]["md5"] = "f" * 32  # epg/settings.py edited since the lock
    paths[0].write_text(yaml.safe_dump(lock))
    assert stale_stages(*paths) == {"a": ["dep epg/settings.py"]}
    (tmp_path / "params.yaml").write_text("sim:\n  image_size: 128\npush:\n  steps: 600\n")
    stages["b"]["cmd"] = "python -m y --fast"
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    assert stale_stages(*paths) == {"a": ["dep epg/settings.py"], "b": ["cmd", "param push.steps"]}
    del stages["b"]  # a stage taken out of the pipeline but left in the lock
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    assert stale_stages(*paths) == {"a": ["dep epg/settings.py"], "b": ["in dvc.lock but not in dvc.yaml"]}
