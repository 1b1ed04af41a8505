"""epg/tools/compare_runs: run measures (times, rates, worker counts) are left out; results and data hashes are not."""

from epg.tools.compare_runs import differences, flat_metrics, is_run_measure


def test_run_measures_are_left_out_and_results_kept():
    assert all(is_run_measure(k) for k in ("wall_s", "train_wall_s", "wall_s_this_run", "labels_per_s",
                                           "steps_per_s", "workers", "resumed_at_scene"))
    assert not any(is_run_measure(k) for k in ("gsr", "labels", "val_auc", "eval_success_pushnet", "dr", "me"))
    shown = {"workspace": {"data": {"reports/evaluate/goal/metrics.json": {"data": {
        "wall_s": 12.5, "epg": {"10": {"gsr": 0.9, "me": 0.7}}, "push_gain": {"10": 0.08}}}}}}
    assert flat_metrics(shown) == {"reports/evaluate/goal/metrics.json:epg.10.gsr": 0.9,
                                   "reports/evaluate/goal/metrics.json:epg.10.me": 0.7,
                                   "reports/evaluate/goal/metrics.json:push_gain.10": 0.08}


def test_results_files_are_compared_whole_but_for_run_measures(tmp_path):
    import json

    from epg.tools.compare_runs import result_files

    f = tmp_path / "reports" / "evaluate" / "goal" / "results.json"
    f.parent.mkdir(parents=True)
    doc = {"wall_s": 3.0, "settings": {"workers": 2, "executor": "pool"}, "units": [{"episodes": [{"success": True}]}]}
    f.write_text(json.dumps(doc))
    first, executors = result_files(tmp_path)
    assert list(executors.values()) == [{"pool"}]
    doc.update(wall_s=9.0, settings={"workers": 1, "executor": "ray"})
    f.write_text(json.dumps(doc))
    assert result_files(tmp_path)[0] == first  # run measures only: the same result
    doc["units"][0]["episodes"][0]["success"] = False
    f.write_text(json.dumps(doc))
    assert result_files(tmp_path)[0] != first  # one episode's outcome: a different result
    # only the run's own outputs (dvc.lock): a report left from another experiment is not part of the run
    assert result_files(tmp_path, only={"reports/other.json"}) == ({}, {})


def test_differences_name_what_differs():
    a = {"data": {"data/grasps.zarr": "abc.dir"}, "metrics": {"m:gsr": 0.5, "m:me": 0.2}, "results": {}}
    b = {"data": {"data/grasps.zarr": "abd.dir"}, "metrics": {"m:gsr": 0.5}, "results": {}}
    assert differences(a, a) == []
    assert differences(a, b) == ["data data/grasps.zarr: abc.dir != abd.dir", "metrics m:me: 0.2 != <missing>"]
