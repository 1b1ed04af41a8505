"""epg.tools.time_repro: stage times from DVC's lines, the record and its table."""

from __future__ import annotations

import json

import pytest

from epg.tools import time_repro

DVC_LINES = [  # (seconds since the start, line) as `dvc repro` prints them, with a stage's own output between
    (0.5, "Stage 'collect' didn't change, skipping"),
    (1.0, "Running stage 'train_grasp':"),
    (2.0, "> python -m pipeline.train_grasp"),
    (30.0, "[stage] next: Running stage 'x': is what DVC prints"),  # a stage's own output: no new stage
    (61.0, "Epoch 9: 100%|##########| 120/120\r"),
    (301.0, "Updating lock file 'dvc.lock'"),
    (302.0, "Stage 'study_grasp@c6_1000' is cached - skipping run, checking out outputs"),
    (302.5, "Running stage 'study_grasp@twin_1000':\n"),
    (420.0, "> python -m pipeline.train_grasp"),
]


def _clock(lines=DVC_LINES, end=500.0, failed=False) -> time_repro.StageClock:
    clock = time_repro.StageClock()
    for t, text in lines:
        clock.line(text, t)
    clock.finish(end, failed=failed)
    return clock


def test_each_stage_runs_from_its_start_line_to_its_lock_update_or_the_end():
    assert _clock().stages == [{"stage": "collect", "skipped": True},
                               {"stage": "train_grasp", "started_s": 1.0, "wall_s": 300.0},
                               {"stage": "study_grasp@c6_1000", "cached": True},
                               {"stage": "study_grasp@twin_1000", "started_s": 302.5, "wall_s": 197.5}]


def test_a_failed_run_marks_the_stage_it_stopped_in():
    clock = _clock(failed=True)
    assert clock.stages[-1]["failed"] is True and "failed" not in clock.stages[1]
    doc = time_repro.record(clock, 500.0, 1, ["dvc", "repro"], "?", {"commit": "abc", "uncommitted_changes": False,
                                                                     "profile": "default", "cpus": 2, "cpu": "x"})
    assert "| study_grasp@twin_1000 (failed) | 3.3 | 40 % |" in time_repro.markdown(doc)


def test_the_record_and_its_table_say_what_ran_where(tmp_path):
    where = time_repro.provenance()
    assert where["cpus"] >= 1 and where["commit"] and where["profile"] and where["cpu"]
    doc = time_repro.record(_clock(), 500.0, 0, ["dvc", "repro"], "2026-01-01T00:00:00Z", where)
    assert doc["stages_run"] == 2 and doc["stages_skipped"] == 2 and doc["stage_s_sum"] == 497.5
    assert doc["total_s"] == 500.0 and doc["dvc_between_stages_s"] == 2.5
    out = tmp_path / "timing.json"
    time_repro.write(doc, out)
    assert json.loads(out.read_text())["stages"] == doc["stages"]
    table = out.with_suffix(".md").read_text()
    assert "**Whole run: 8.3 min** (2 stages run, 2 unchanged and skipped)" in table
    assert "| train_grasp | 5.0 | 60 % |" in table and "| collect | skipped (unchanged) | |" in table
    assert "| study_grasp@c6_1000 | from the run cache | |" in table


def test_a_log_written_by_the_tool_gives_the_same_record(tmp_path):
    head = {"command": "dvc repro", "started_utc": "2026-01-01T00:00:00Z", "commit": "abc1234",
            "uncommitted_changes": False, "profile": "default", "cpus": 2, "cpu": "some CPU"}
    log = tmp_path / "run.log"
    log.write_text(time_repro.HEADER + json.dumps(head) + "\n"
                   + "".join(f"{t:.1f}s {text.strip()}\n" for t, text in DVC_LINES) + "500.0s Use `dvc push`\n"
                   + time_repro.HEADER + json.dumps({**head, "returncode": 0}) + "\n")
    clock, total, read = time_repro.from_log(log)
    assert total == 500.0 and read["commit"] == "abc1234" and read["returncode"] == 0
    assert clock.stages == _clock().stages
    out = tmp_path / "t.json"
    time_repro.main(["--from-log", str(log), "--out", str(out)])
    doc = json.loads(out.read_text())
    assert doc["commit"] == "abc1234" and doc["cpu"] == "some CPU" and doc["returncode"] == 0


def test_a_log_without_the_header_is_refused_with_its_name(tmp_path):
    log = tmp_path / "plain.log"
    log.write_text("1.0s Running stage 'a':\n")
    with pytest.raises(SystemExit, match="plain.log: no '# time_repro' header line"):
        time_repro.main(["--from-log", str(log), "--out", str(tmp_path / "t.json")])


def test_the_tool_times_a_dvc_that_fails_midway_and_leaves_its_record_and_log(tmp_path, monkeypatch):
    fake = tmp_path / "bin" / "dvc"  # a stand-in `dvc` on PATH: two stages, the second fails
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho \"Running stage 'a':\"\nprintf 'bar 50%%\\rbar 100%%\\n'\nsleep 0.2\n"
                    "echo \"Updating lock file 'dvc.lock'\"\necho \"Running stage 'b':\"\nsleep 0.1\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}:{__import__('os').environ['PATH']}")
    out, log = tmp_path / "timing.json", tmp_path / "run.log"
    with pytest.raises(SystemExit) as stop:
        time_repro.main(["--out", str(out), "--log", str(log), "--", "-f"])
    assert stop.value.code == 3
    doc = json.loads(out.read_text())
    assert doc["command"] == "dvc repro -f" and doc["returncode"] == 3
    assert [(s["stage"], s.get("failed", False)) for s in doc["stages"]] == [("a", False), ("b", True)]
    assert doc["stages"][0]["wall_s"] >= 0.2
    assert "bar 50%\r" not in log.read_text() and "bar 100%" in log.read_text()  # whole lines only
    clock, _, head = time_repro.from_log(log)
    assert head["returncode"] == 3 and [s["stage"] for s in clock.stages] == ["a", "b"]
