"""The report's generalisation tables, and the evaluation's options for it (--objects, --layouts)."""

import json

import pytest

from epg.evaluation.results import push_gain, summarize
from epg.report.generalisation import (
    heldout_failure_table,
    heldout_gain_table,
    heldout_table,
    layouts_kept_line,
    layouts_table,
)
from pipeline.evaluate import read_layouts


def _goal(config, key, successes):
    return {"config": config, "key": key, "seed": 0, "round": 0,
            "episodes": [{"object": i + 1, "success": bool(s), "lost": False, "grasps": 1, "pushes": 1,
                          "actions": 2} for i, s in enumerate(successes)]}


def _doc(with_push, without):
    res = [_goal("epg", 10, with_push), _goal("epg_no_push", 10, without)]
    return {"summary": summarize("goal", res), "push_gain": push_gain(res, "epg", "epg_no_push")}


def test_held_out_sets_sit_beside_the_test_split_with_the_difference():
    sets = {"test": _doc([1, 1, 1, 0], [1, 0, 0, 0]), "household": _doc([1, 0, 0, 0], [1, 0, 0, 0])}
    text = heldout_table(sets, "epg", [10])
    test_line, house_line = text.splitlines()[2:]
    assert test_line.startswith("| test split (Table I) | 75.0 [30, 95] | 75.0 [30, 95] | - |")
    # 1/4 against 3/4: -50 points, Newcombe's interval
    assert house_line.startswith("| household meshes (held-out family) | 25.0 [5, 70] | 25.0 [5, 70] | -50.0 [")
    gains = heldout_gain_table(sets, [10]).splitlines()
    assert gains[2] == "| test split (Table I) | 25.0 [5, 70] | 75.0 [30, 95] | 2 | 0 |"
    assert gains[3] == "| household meshes (held-out family) | 25.0 [5, 70] | 25.0 [5, 70] | 0 | 0 |"


def test_the_failure_table_splits_each_sets_targets_by_decision_pushes_and_failure_reason():
    def ep(success, decision, pushes=0, reason=None):
        return {"success": success, "decision": decision, "pushes": pushes,
                "reason": "lifted" if success else reason, "lost": reason == "lost"}

    test = ([ep(True, "score >= tau")] * 9 + [ep(False, "score >= tau", 0, "outside")]
            + [ep(True, "score >= tau", 2)] * 4 + [ep(False, "push limit", 5, "slipped")])
    house = ([ep(True, "score >= tau")] * 6 + [ep(False, "score >= tau", 0, "slipped")] * 2
             + [ep(True, "score >= tau", 1), ep(False, "score >= tau", 3, "slipped"), ep(True, "push limit", 5),
                ep(False, None, 2, "lost")])
    other_count = [ep(False, "score >= tau", 0, "missed")] * 3  # at 30 objects: not among the table's counts
    sets = {name: {"units": [{"config": "epg", "key": 10, "episodes": es},
                             {"config": "epg", "key": 30, "episodes": other_count},
                             {"config": "epg_no_push", "key": 10, "episodes": es[:1]}]}
            for name, es in (("test", test), ("household", house))}
    lines = heldout_failure_table(sets, "epg", [10]).splitlines()
    # reasons by how often they failed a target over all sets: slipped 4, then lost and outside 1 each (by name)
    assert lines[0].endswith("| failed: slipped | failed: lost | failed: outside |")
    assert lines[2] == ("| test split (Table I) | 15 | 9/10 (90.0 [60, 98]) | 4/4 (100.0 [51, 100]) | "
                        "0/1 (0.0 [0, 79]) | 1 | 0 | 1 |")
    # 6/8 against 9/10 without a push, 1/2 against 4/4 after pushes: the differences with Newcombe's intervals
    assert lines[3].startswith("| household meshes (held-out family) | 12 | 6/8 (75.0 [41, 93]), -15.0 [")
    assert "| 1/2 (50.0 [9, 91]), -50.0 [" in lines[3]
    assert lines[3].endswith("| 1/1 (100.0 [21, 100]) | 3 | 1 | 0 |")


def test_layouts_table_pools_the_eight_cases_and_each_generated_kind():
    con = [{"config": "epg", "key": c, "success": s, "pushes": 1, "lost": False} for c, s in ((1, 1), (2, 0))]
    lay = [{"config": "epg", "key": k, "success": s, "pushes": 1, "lost": False}
           for k, s in (("grid", 1), ("grid", 1), ("taller", 0))]
    text = layouts_table({"summary": summarize("constrained", con)}, {"summary": summarize("layouts", lay)},
                         ("epg", "epg_no_push"))
    row = text.splitlines()[2]
    assert row.startswith("| epg | 1/2 (50.0 [9, 91]) | 2/2 | 0/1 | 2/3 (66.7 [21, 94]) | +16.7 [")
    assert len(text.splitlines()) == 3  # no no-push results: no row
    kept = {"per_kind": {"grid": {"tried": 5, "kept": 2, "direct_grasp": 3, "no_freeing_push": 0, "off_table": 0}}}
    assert layouts_kept_line(kept) == "grid 2 of 5 (3 direct grasp)"


def test_a_layouts_file_that_is_not_one_is_named(tmp_path):
    with pytest.raises(SystemExit, match="no such file; run `dvc repro layouts`"):
        read_layouts(str(tmp_path / "nope.json"))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"kept": [{"kind": "maze", "seed": 1}]}))
    with pytest.raises(SystemExit, match=r"unknown kinds \['maze'\]"):
        read_layouts(str(bad))
    bad.write_text(json.dumps({"layouts": []}))
    with pytest.raises(SystemExit, match="not a layouts file"):
        read_layouts(str(bad))
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"kept": [{"kind": "grid", "seed": 3}, {"kind": "round", "seed": 0}]}))
    assert read_layouts(str(good)) == [("grid", 3), ("round", 0)]


def test_evaluate_names_a_bad_objects_folder_and_a_missing_layouts_file(tmp_path):
    from pipeline.evaluate import main

    with pytest.raises(SystemExit, match="--layouts FILE goes with --task layouts"):
        main(["--task", "layouts", "--no-mlflow"])
    with pytest.raises(SystemExit, match=r"--objects '.*nowhere': evaluate.objects must be"):
        main(["--task", "goal", "--objects", str(tmp_path / "nowhere"), "--no-mlflow", "--out", str(tmp_path)])
