"""dvc.yaml is generated from the methods registry, with each stage's code deps its import closure."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

import epg.methods.epg as epg_family
from epg.methods import all_rows, find
from epg.tools import pipeline_yaml
from epg.tools.closure import ROOT, import_closure


def _stages(text: str) -> dict:
    return yaml.safe_load(text)["stages"]


def test_committed_files_are_what_the_generator_writes():
    for path, text in pipeline_yaml.targets().items():
        assert path.read_text() == text, f"{path.name} is stale: run epg-pipeline-yaml"


def test_closure_follows_imports_inside_functions_and_through_packages():
    files = import_closure(["pipeline.train_grasp"])
    assert "epg/data/location.py" in files  # imported by epg/data/store.py (missing from the hand-kept dvc.yaml)
    assert "pipeline/common.py" in files and "pipeline/train_grasp.py" in files
    assert not any(f.startswith("epg/baselines/") for f in files)


def test_epg_stages_do_not_depend_on_baseline_code():
    stages = _stages(pipeline_yaml.dvc_yaml())
    for name in ("collect", "train_grasp", "train_critic", "train_push", "evaluate_goal", "evaluate_clearing",
                 "evaluate_constrained", "train_grasp_twin", "evaluate_goal_epg_non_equi", "objects", "layouts",
                 "evaluate_goal_household", "evaluate_goal_everyday", "evaluate_layouts"):
        assert not [d for d in stages[name]["deps"] if d.startswith("epg/baselines") or "methods/baselines" in d], name
    assert "epg/baselines/factory.py" in stages["evaluate_goal_xu2021"]["deps"]
    assert "epg/methods/baselines.py" in stages["evaluate_goal_xu2021"]["deps"]


def test_every_module_a_row_loads_at_run_time_is_a_dep_of_its_stage(python):
    """What the evaluation imports by name (families, policy builder, loaders) is in the stage's deps: checked by
    importing exactly that in a fresh interpreter and listing the project modules it loaded (the ``python``
    fixture's processes have imported no project module before)."""
    stages = _stages(pipeline_yaml.dvc_yaml())
    seen = set()  # rows with the same builder and loaders import the same: one interpreter each
    for row in all_rows().values():
        what = (row.policy, tuple(n.loader for n in row.nets), row.threshold_settings,
                pipeline_yaml.family_of(row.name))
        if what in seen:
            continue
        seen.add(what)
        code = ("import sys, json, pipeline.evaluate as ev; from epg.methods import find, resolve; "
                f"r = find({row.name!r}); resolve(r.policy); [resolve(n.loader) for n in r.nets]; "
                "resolve(r.threshold_settings); "
                "print(json.dumps(sorted(m.__file__ for n, m in sys.modules.items() "
                "if n.split('.')[0] in ('epg', 'pipeline') and getattr(m, '__file__', None))))")
        out = python("-c", code)
        assert out.returncode == 0, out.stderr[-3000:]
        loaded = {Path(f).resolve().relative_to(ROOT).as_posix() for f in json.loads(out.stdout)}
        # an __init__.py with nothing but a docstring is not a dep (the closure leaves those out)
        loaded = {f for f in loaded if not f.endswith("__init__.py")
                  or f in import_closure([f.removesuffix("/__init__.py").replace("/", ".")])}
        for task in row.tasks:
            stage = pipeline_yaml.evaluation_stage(row, task).name
            missing = loaded - set(stages[stage]["deps"])
            assert not missing, (stage, sorted(missing))


def test_a_new_row_is_one_registry_entry(monkeypatch):
    mine = replace(find("epg"), name="my_method", label="My method", order=99, tasks=("goal",),
                   paper_table_i={}, paper_table_ii={}, paper_table_iii=(), mask_variants=False, main=False,
                   push_check="")
    monkeypatch.setitem(epg_family.ROWS, "my_method", mine)
    stages = _stages(pipeline_yaml.dvc_yaml())
    st = stages["evaluate_goal_my_method"]
    assert "--method my_method" in st["cmd"] and "reports/evaluate/my_method/goal" in st["cmd"]
    assert "data/models/pushnet.pt" in st["deps"] and "pipeline/evaluate.py" in st["deps"]
    assert "reports/evaluate/my_method/goal/results.json" in stages["report"]["deps"]
    assert "evaluate_clearing_my_method" not in stages


def test_keys_expand_to_the_settings_fields():
    stages = _stages(pipeline_yaml.dvc_yaml())
    push = [p for p in stages["train_push"]["params"] if isinstance(p, str) and p.startswith("push.")]
    # tau: the chance train_push's calibration aims at; workers: where its check runs, not what it finds
    assert "push.steps" in push and "push.tau" in push and "push.workers" not in push


def test_the_stage_package_imports_outside_the_repository(tmp_path, python):
    """epg-act (a console script, run from anywhere) reads params with pipeline.params: it must be installed."""
    r = python("-c", "import pipeline.params, epg.act", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]


def test_every_row_names_real_stages_and_loads_what_they_write():
    stages = _stages(pipeline_yaml.dvc_yaml())
    written = {next(iter(o)) if isinstance(o, dict) else o for s in stages.values() for o in s.get("outs", [])}
    for row in all_rows().values():
        assert set(row.trained_by) <= set(stages), (row.name, row.trained_by)
        for net in row.nets:
            assert net.path in written, (row.name, net.path)


def test_the_report_does_not_wait_for_the_sample_efficiency_study():
    from epg.methods.epg import study_stages
    from epg.tools.pipeline_yaml import stages

    by_name = {s.name: s for s in stages()}
    study = [s.name for s in study_stages()]
    assert study and all(n in by_name for n in study)
    study_metrics = {m for n in study for m in by_name[n].metrics}
    assert not study_metrics & set(by_name["report"].data)
    assert study_metrics <= set(by_name["study_report"].data)
    assert {"reports/train_grasp/metrics.json", "reports/twins/train_grasp/metrics.json"} <= set(
        by_name["study_report"].data)


def test_the_registry_has_one_main_row_and_names_its_stages(monkeypatch):
    from epg.methods import main_row, metrics_folder, stage_named
    from epg.methods.spec import Stage

    assert main_row().name == "epg" and stage_named("train_push_twin").name == "train_push_twin"
    assert metrics_folder(stage_named("train_push_twin")) == "twins/train_push"
    with pytest.raises(ValueError, match="unknown stage"):
        stage_named("train_nothing")
    with pytest.raises(ValueError, match="writes no metrics"):
        metrics_folder(Stage("s", "pipeline.report", (), ()))
    monkeypatch.setitem(epg_family.ROWS, "second", replace(find("epg"), name="second", order=98))
    with pytest.raises(ValueError, match="exactly one main row"):
        pipeline_yaml.dvc_yaml()


def test_the_baselines_plots_are_the_gated_rows_training_curves(monkeypatch):
    from epg.methods import baselines

    text = pipeline_yaml.plots_yaml()
    assert "reports/baselines/xu2021/curve.csv: [success, reward]" in text
    assert "reports/baselines/wang2022/curve.csv: [success, reward]" in text
    monkeypatch.setitem(baselines.ROWS, "xu2021", replace(baselines.ROWS["xu2021"], gated=False))
    assert "reports/baselines/xu2021/curve.csv" not in pipeline_yaml.plots_yaml()


def test_the_report_depends_on_each_push_checks_settings_which_give_its_push_limit():
    # the push-budget table reads push.max from the settings.json beside each push_gain.json: a dep, so that a
    # rerun of the check with another limit reruns the report
    from epg.tools.pipeline_yaml import stages

    by_name = {s.name: s for s in stages()}
    checks = [f for s in by_name.values() for f in s.reports if f.endswith("/push_gain.json")]
    assert len(checks) == 3
    for check in checks:
        settings = check.replace("push_gain.json", "settings.json")
        assert any(settings in s.reports for s in by_name.values()), settings  # a stage writes it
        assert settings in by_name["report"].data, settings
