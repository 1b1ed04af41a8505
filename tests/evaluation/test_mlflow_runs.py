"""The evaluation stage logs one MLflow run per configuration x case (or object count), tagged for comparison."""

import yaml


def test_one_tagged_run_per_configuration_and_case(tmp_path, tiny_checkpoints, python):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"sim": {"image_size": 32}, "push": {"max": 1},
                                      "evaluate": {"constrained_cases": [1, 2], "constrained_iterations": 1,
                                                   "workers": 1, "pictures": 0}}))
    r = python("-m", "pipeline.evaluate", "--task", "constrained", "--params", params, "--out", tmp_path / "out",
               *(a for k, v in tiny_checkpoints.items() for a in ("--net", f"{k}={v}")),
               env={"EPG_MLFLOW_ROOT": str(tmp_path)})
    assert r.returncode == 0, r.stderr[-3000:]
    import mlflow

    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = mlflow.search_runs(experiment_names=["epg"])
    assert len(runs) == 4  # (epg, epg_no_push) x cases 1, 2
    assert set(zip(runs["tags.config"], runs["tags.case"], strict=True)) == {
        ("epg", "1"), ("epg", "2"), ("epg_no_push", "1"), ("epg_no_push", "2")}
    assert set(runs["tags.task"]) == {"constrained"} and set(runs["tags.dvc_stage"]) == {"evaluate_constrained"}
    assert (runs["metrics.success_of"] == 1).all() and set(runs["metrics.SUCCESS"]) <= {0.0, 1.0}
    assert (runs.loc[runs["tags.config"] == "epg_no_push", "metrics.SUCCESS"] == 0).all()
