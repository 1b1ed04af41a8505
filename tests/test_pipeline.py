"""End to end: the real stage scripts, chained on tiny settings (what `dvc repro` runs, without DVC). Each stage
runs as `python -m pipeline.<stage>` in a process of its own (the ``python`` fixture of conftest.py)."""

import json

import numpy as np
import pytest
import yaml


def test_pipeline_end_to_end_on_tiny_settings(tmp_path, python):
    params = {
        "profile": "default",
        "sim": {"image_size": 32},
        "collect": {"n_scenes": 3, "min_objects": 2, "max_objects": 3, "grasps_per_mask": 6, "workers": 1},
        # narrow nets of the default depth (the chain does not depend on the width; default widths take ~5x longer
        # to build and run)
        "model": {"equivariant": True, "grasp_widths": [4, 4, 4, 4], "critic_widths": [4, 4, 4],
                  "push_unet1_widths": [4, 4, 4, 4], "push_unet2_widths": [4, 4, 4, 4], "push_graph_fields": 4},
        "train_grasp": {"epochs": 2, "steps_per_epoch": 2, "batch_size": 2, "crop_px": 16,
                        "closed_loop_counts": [2], "closed_loop_scenes": 1, "val_fraction": 0.34},
        "train_critic": {"epochs": 1, "steps_per_epoch": 2, "batch_size": 4, "crop_px": 16, "val_fraction": 0.34},
        # workers 1, as collect and evaluate: the check's one target in-process (its pool and Ray runs are
        # tests/evaluation/test_push_gain_tasks.py's)
        "push": {"steps": 3, "epsilon_decay_steps": 2, "min_objects": 3, "max_objects": 4, "eval_targets": 1,
                 "eval_objects": [4], "batch_size": 2, "critic_batch_size": 2, "workers": 1,
                 "calibration_targets": 3, "calibration_min_objects": 3, "calibration_max_objects": 4},
        "evaluate": {"object_counts": [4], "seeds": 1, "targets_per_seed": 4, "constrained_cases": [1],
                     "constrained_iterations": 1, "pictures": 1, "workers": 1, "everyday_per_kind": 5,
                     "layouts_per_kind": 1, "layout_tries": 6},
        "baselines": {"steps": 6, "grasp_fraction": 0.5, "push_fraction": 0.34, "alternate_every": 1,
                      "min_objects": 3, "max_objects": 4, "mixed_push_steps": 2, "warm_start_steps": 3,
                      "gate_targets": 3, "gate_min_objects": 3, "gate_max_objects": 4},
    }
    pfile = tmp_path / "params.yaml"
    pfile.write_text(yaml.safe_dump(params))
    store = tmp_path / "grasps.zarr"
    reports = tmp_path / "reports"

    def run(module, *args):
        r = python("-m", module, *args, "--params", str(pfile), "--no-mlflow")
        assert r.returncode == 0, r.stderr[-3000:]

    run("pipeline.collect", "--out", str(store), "--report", str(reports / "collect"))
    run("pipeline.train_grasp", "--store", str(store), "--out", str(tmp_path / "g.pt"), "--reports",
        str(reports / "train_grasp"))
    run("pipeline.train_critic", "--store", str(store), "--out", str(tmp_path / "c.pt"), "--reports",
        str(reports / "train_critic"))

    run("pipeline.train_push", "--graspnet", str(tmp_path / "g.pt"), "--criticnet", str(tmp_path / "c.pt"),
        "--out", str(tmp_path / "p.pt"), "--critic-out", str(tmp_path / "cf.pt"), "--reports",
        str(reports / "train_push"))
    for task in ("goal", "clearing", "constrained"):
        run("pipeline.evaluate", "--task", task, "--net", f"graspnet={tmp_path / 'g.pt'}", "--net",
            f"criticnet={tmp_path / 'cf.pt'}", "--net", f"pushnet={tmp_path / 'p.pt'}", "--out",
            str(reports / "evaluate" / task))
    _other_rows(run, python, tmp_path, pfile, store, reports)
    nets = ("--net", f"graspnet={tmp_path / 'g.pt'}", "--net", f"criticnet={tmp_path / 'cf.pt'}", "--net",
            f"pushnet={tmp_path / 'p.pt'}")
    run("pipeline.objects", "--out", str(tmp_path / "objects"), "--reports", str(reports / "objects"))
    run("pipeline.layouts", "--reports", str(reports / "layouts"))
    for name, folder in (("household", "household"), ("everyday", "everyday/test")):
        run("pipeline.evaluate", "--task", "goal", *nets, "--objects", str(tmp_path / "objects" / folder),
            "--no-mask-variants", "--out", str(reports / "evaluate/generalisation" / name))
    run("pipeline.evaluate", "--task", "layouts", *nets, "--layouts", str(reports / "layouts/layouts.json"), "--out",
        str(reports / "evaluate/generalisation/layouts"))
    run("pipeline.report", "--reports", str(reports))

    # push.max = 0 (never push): the stage still writes its outputs, trains nothing, and only "none" is compared
    params["push"]["max"] = 0
    pfile.write_text(yaml.safe_dump(params))
    run("pipeline.train_push", "--graspnet", str(tmp_path / "g.pt"), "--criticnet", str(tmp_path / "c.pt"),
        "--out", str(tmp_path / "p0.pt"), "--critic-out", str(tmp_path / "cf0.pt"), "--reports", str(tmp_path / "p0"))
    never = json.loads((tmp_path / "p0/metrics.json").read_text())
    assert never["steps"] == 0 and "eval_success_pushnet" not in never and (tmp_path / "p0.pt").exists()

    collect = json.loads((reports / "collect/metrics.json").read_text())
    assert collect["labels"] > 0 and 0 <= collect["positive_rate"] <= 1
    assert (reports / "collect/README.md").read_text().count("![](") >= 1
    grasp = json.loads((reports / "train_grasp/metrics.json").read_text())
    assert grasp["epochs_done"] == 2 and 0 <= grasp["gsr"] <= 1 and np.isfinite(grasp["val_bce"])
    curve = (reports / "train_grasp/curve.csv").read_text().splitlines()
    assert curve[0].startswith("epoch,step,train_loss") and len(curve) == 3
    assert (reports / "train_grasp/curve.png").stat().st_size > 1000
    assert (reports / "train_critic/calibration.png").exists()
    critic = json.loads((reports / "train_critic/metrics.json").read_text())
    assert np.isfinite(critic["val_mse"]) and critic["epochs_done"] == 1

    from epg.models.checkpoint import load_checkpoint

    push = json.loads((reports / "train_push/metrics.json").read_text())
    assert push["steps"] == 3 and push["eval_targets"] == 1 and push["steps_per_s"] > 0
    # the threshold's calibration ran on its 3 training goals: too few to fit, so push.tau itself
    assert push["gate_targets"] == 3 and not push["threshold_calibrated"] and push["threshold"] == push["tau"]
    assert len((reports / "train_push/curve.csv").read_text().splitlines()) == 4
    assert (reports / "train_push/curve.png").exists()
    gain = json.loads((reports / "train_push/push_gain.json").read_text())
    assert set(gain) >= {"none", "random", "pushnet", "episodes"} and gain["targets"] == len(gain["episodes"]) == 1
    for pusher in ("random", "pushnet"):  # the counts are the episodes', and no target is freed without a push
        assert gain[pusher]["successes"] == sum(e[pusher]["success"] for e in gain["episodes"])
        assert all(e[pusher]["pushes"] or not e[pusher]["success"] for e in gain["episodes"])
    goal = json.loads((reports / "evaluate/goal/results.json").read_text())
    assert set(goal["summary"]) == {"epg", "epg_no_push", "epg_depth"} and "4" in goal["push_gain"]
    assert json.loads((reports / "evaluate/goal/metrics.json").read_text())["epg"]["4"]["gsr"] is not None
    # each task's throughput: its episodes (goal: the target episodes of its rounds, a round without targets none;
    # clearing: one per scene; constrained: one per iteration) over its wall time
    for task in ("goal", "clearing", "constrained"):
        m = json.loads((reports / "evaluate" / task / "metrics.json").read_text())
        units = json.loads((reports / "evaluate" / task / "results.json").read_text())["units"]
        episodes = sum(len(u["episodes"]) for u in units) if task == "goal" else len(units)
        assert episodes > 0
        assert m["episodes_per_s"] * m["wall_s"] == pytest.approx(episodes), task
    constrained = json.loads((reports / "evaluate/constrained/metrics.json").read_text())
    assert constrained["epg_no_push"]["total"] == 0  # nothing is grasped there without a push
    household = json.loads((reports / "evaluate/generalisation/household/results.json").read_text())
    assert set(household["summary"]) == {"epg", "epg_no_push"}  # no mask-source rows
    assert household["settings"]["evaluate"]["objects"] == str(tmp_path / "objects" / "household")
    kept = json.loads((reports / "layouts/layouts.json").read_text())["kept"]
    layouts = json.loads((reports / "evaluate/generalisation/layouts/results.json").read_text())
    assert sorted(layouts["summary"]["epg"]) == sorted({k["kind"] for k in kept})
    assert layouts["summary"]["epg_no_push"] and all(  # nothing is grasped there without a push
        v["successes"] == 0 for v in layouts["summary"]["epg_no_push"].values())
    report = (reports / "README.md").read_text()
    for heading in ("## Generalisation", "household meshes (held-out family)", "generated everyday shapes",
                    "generated: grid"):
        assert heading in report, heading
    for heading in ("Table I", "Table II", "Table III", "Push gain", "paper: Wang et al. 2022", "ours: EPG",
                    "ours: Xu et al. 2021", "ours: Wang (grasp) + EPG (push)", "ours: Wang (push) + EPG (grasp)",
                    "ours: EPG, non-equivariant twins", "**Wang et al. 2022**"):
        assert heading in report, heading
    xu = json.loads((reports / "baselines/xu2021/metrics.json").read_text())
    assert xu["actions"] == 6 and xu["grasps"] >= 3
    # the warm start ran first (its AUC is tested in tests/train/test_baseline_warm_start.py; the tiny store's
    # held-out scene may hold one outcome only)
    assert xu["warm_start_steps"] == 3 and xu["warm_start_loss_last_tenth"] >= 0
    # the learning gate ran on held-out training goals, and its threshold is the one the evaluation used: from the
    # checkpoint (3 trials are too few to calibrate: the setting's threshold)
    import torch

    for method in ("xu2021", "wang2022"):
        m = json.loads((reports / "baselines" / method / "metrics.json").read_text())
        assert m["gate_targets"] == 3 and isinstance(m["gate_passed"], bool) and not m["threshold_calibrated"]
        ck = torch.load(tmp_path / "baselines" / f"{method}.pt", weights_only=False)
        assert ck["threshold"] == m["threshold"] and ck["goal_input"] is (method == "xu2021")
        goal = json.loads((reports / "evaluate" / method / "goal" / "results.json").read_text())
        assert {c["tau"] for c in goal["settings"]["configs"]} == {m["threshold"]}
    # the mixed row's PushNet has train_push's check too, with Wang's grasp module imagining the grasps
    mixed = json.loads((reports / "baselines/pushnet_wang_grasp/metrics.json").read_text())
    mixed_gain = json.loads((reports / "baselines/pushnet_wang_grasp/push_gain.json").read_text())
    assert mixed["steps"] == 2 and mixed["eval_targets"] == mixed_gain["targets"] == 1
    assert mixed["eval_successes_pushnet"] == mixed_gain["pushnet"]["successes"]
    assert "against Wang's grasp module" in report
    twin = yaml.safe_load((reports / "twins/train_push/params.yaml").read_text())
    assert twin["model"]["equivariant"] is False
    rows = json.loads((reports / "evaluate/wang2022/clearing/results.json").read_text())
    assert set(rows["summary"]) == {"wang2022", "wang2022_no_push"}
    assert (reports / "figures/push_gain.png").stat().st_size > 1000
    assert list((reports / "evaluate/goal/pictures").glob("epg_*.png"))
    for ckpt, kind in (("g.pt", "graspnet"), ("c.pt", "criticnet"), ("p.pt", "pushnet"), ("cf.pt", "criticnet")):
        net, settings = load_checkpoint(tmp_path / ckpt)
        assert net.kind == kind and settings.image_size == 32


def _other_rows(run, python, tmp_path, pfile, store, reports):
    """The stages of the baselines, the mixed rows and the non-equivariant row (as dvc.yaml chains them)."""
    b = tmp_path / "baselines"
    for method in ("xu2021", "wang2022"):
        run("pipeline.train_baseline", "--method", method, "--store", str(store), "--out", str(b / f"{method}.pt"),
            "--reports", str(reports / "baselines" / method))
    run("pipeline.train_push_baseline_grasp", "--grasp", str(b / "wang2022.pt"), "--out", str(b / "pw.pt"),
        "--reports", str(reports / "baselines/pushnet_wang_grasp"))
    t = tmp_path / "twins"
    for stage, args in (("train_grasp", ["--store", str(store), "--out", str(t / "g.pt")]),
                        ("train_critic", ["--store", str(store), "--out", str(t / "c.pt")]),
                        ("train_push", ["--graspnet", str(t / "g.pt"), "--criticnet", str(t / "c.pt"), "--out",
                                        str(t / "p.pt"), "--critic-out", str(t / "cf.pt")])):
        r = python("-m", "pipeline.variant", "--method", "epg_non_equi", "--set", "model.equivariant=false", "--params",
                   str(pfile), "--", f"pipeline.{stage}", *args, "--reports", str(reports / "twins" / stage),
                   "--no-mlflow")
        assert r.returncode == 0, r.stderr[-3000:]
    xu, wang = ["--net", f"xu2021={b / 'xu2021.pt'}"], ["--net", f"wang2022={b / 'wang2022.pt'}"]
    epg = ["--net", f"graspnet={tmp_path / 'g.pt'}", "--net", f"criticnet={tmp_path / 'cf.pt'}"]
    twins = ["--net", f"graspnet={t / 'g.pt'}", "--net", f"criticnet={t / 'cf.pt'}", "--net", f"pushnet={t / 'p.pt'}"]
    for method, tasks, args in (("xu2021", ("goal", "clearing", "constrained"), xu),
                                ("wang2022", ("goal", "clearing", "constrained"), wang),
                                ("wang_grasp_epg_push", ("goal",), [*wang, "--net", f"pushnet={b / 'pw.pt'}"]),
                                ("epg_grasp_wang_push", ("goal",), [*wang, *epg]),
                                ("epg_non_equi", ("goal",), twins)):
        for task in tasks:
            run("pipeline.evaluate", "--task", task, "--method", method, *args, "--out",
                str(reports / "evaluate" / method / task))


def test_stage_reports_a_missing_store_clearly(tmp_path, python):
    r = python("-m", "pipeline.train_grasp", "--store", str(tmp_path / "none.zarr"), "--no-mlflow")
    assert r.returncode != 0 and "no grasp store" in r.stderr and "dvc repro collect" in r.stderr
    # a baseline's warm start needs the store (with baselines.warm_start_steps 0 it is not read)
    pfile = tmp_path / "params.yaml"
    pfile.write_text(yaml.safe_dump({"baselines": {"warm_start_steps": 1}}))
    r = python("-m", "pipeline.train_baseline", "--method", "xu2021", "--store", str(tmp_path / "none.zarr"),
               "--params", str(pfile), "--out", str(tmp_path / "xu.pt"), "--reports", str(tmp_path / "xu"),
               "--no-mlflow")
    assert r.returncode != 0 and "baselines.warm_start_steps = 1 needs the grasp store" in r.stderr, r.stderr[-2000:]
    assert not (tmp_path / "xu.pt").exists()
