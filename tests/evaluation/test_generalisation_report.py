"""The report's generalisation tables, and the evaluation's options for it (--objects, --layouts)."""

import json

import pytest

from epg.evaluation.results import push_gain, summarize
from epg.report.generalisation import heldout_gain_table, heldout_table, layouts_kept_line, layouts_table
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
