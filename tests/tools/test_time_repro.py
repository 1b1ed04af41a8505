"""epg.tools.time_repro: stage times from DVC's lines, the record and its table."""

from __future__ import annotations

import json

from epg.tools import time_repro

DVC_LINES = [  # (seconds since the start, line) as `dvc repro` prints them, with a stage's own output between
    (0.5, "Stage 'collect' didn't change, skipping"),
    (1.0, "Running stage 'train_grasp':"),
    (2.0, "> python -m pipeline.train_grasp"),
    (61.0, "Epoch 9: 100%|##########| 120/120"),
    (301.0, "Updating lock file 'dvc.lock'"),
    (302.5, "Running stage 'train_critic':"),
    (420.0, "> python -m pipeline.train_critic"),
]


def test_each_stage_runs_from_its_start_line_to_the_next_stage_and_the_last_to_the_end():
    clock = time_repro.StageClock()
    for t, text in DVC_LINES:
        clock.line(text, t)
    clock.finish(500.0)
    assert clock.stages == [{"stage": "collect", "skipped": True},
                            {"stage": "train_grasp", "started_s": 1.0, "wall_s": 301.5},
                            {"stage": "train_critic", "started_s": 302.5, "wall_s": 197.5}]


def test_the_record_and_its_table_say_what_ran_where(tmp_path):
    clock = time_repro.StageClock()
    for t, text in DVC_LINES:
        clock.line(text, t)
    clock.finish(500.0)
    doc = time_repro.record(clock, 500.0, 0, ["dvc", "repro"], "2026-01-01T00:00:00Z")
    assert doc["stages_run"] == 2 and doc["stages_skipped"] == 1 and doc["stage_s_sum"] == 499.0
    assert doc["total_s"] == 500.0 and doc["cpus"] >= 1 and doc["commit"] and doc["profile"]
    out = tmp_path / "timing.json"
    time_repro.write(doc, out)
    assert json.loads(out.read_text())["stages"] == clock.stages
    table = out.with_suffix(".md").read_text()
    assert "**Whole run: 8.3 min** (2 stages run, 1 unchanged and skipped)" in table
    assert "| train_grasp | 5.0 | 60 % |" in table and "| collect | skipped (unchanged) | |" in table


def test_a_saved_log_gives_the_same_times(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("".join(f"{t:.1f}s {text}\n" for t, text in DVC_LINES) + "500.0s Use `dvc push`\n")
    clock, total = time_repro.from_log(log)
    assert total == 500.0
    assert [s.get("wall_s") for s in clock.stages] == [None, 301.5, 197.5]
