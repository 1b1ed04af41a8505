"""The evaluation tasks: results independent of the worker count, the protocols' counting, the decision rule."""

import numpy as np
import pytest

from epg.evaluation.results import newcombe, push_gain, summarize
from epg.evaluation.settings import EvalSettings
from epg.evaluation.tasks import Config, Models, run_units, task_units
from epg.execution import ExecutorSettings
from epg.methods import find
from epg.policy.decision import PushGraspPolicy
from epg.policy.grasping import GraspChoice
from epg.sim.config import SimSettings

SIZE = 32  # the tiny nets of conftest.py

SIM = SimSettings(image_size=SIZE)


def _settings(**kw):
    base = dict(object_counts=(4,), seeds=1, targets_per_seed=4, masks=("sim", "depth"), constrained_cases=(1,),
                constrained_iterations=1, pictures=1, clearing_actions_per_object=2)
    return EvalSettings(**{**base, **kw}).validate()


def _configs(masks="sim"):
    # tau 1.0: every target is pushed up to the limit, so pushes, tracking and the forced grasp all run
    return [Config("epg", masks, 2, 1.0), Config("epg_no_push", masks, 0, 1.0)]


def _strip(results):
    for r in results:
        for e in r.get("episodes") or [r]:
            e.pop("trace", None)
    return results


def test_results_do_not_depend_on_the_number_of_workers_or_the_executor(tiny_checkpoints, local_ray):
    """The three tasks' units in one list (one pool and one set of Ray workers for all, not one per task): a worker
    that has run units of other tasks gives each unit the result of the one-process run."""
    es = _settings()
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], tiny_checkpoints["pushnet"], 16)
    configs = [*_configs(), Config("epg_depth", "depth", 2, 1.0)]
    units = [u for task in ("goal", "clearing", "constrained") for u in task_units(task, configs, es)]
    one = _strip(list(run_units(units, SIM, models, es, workers=1)))
    two = _strip(list(run_units(units, SIM, models, es, workers=2)))
    ray = _strip(list(run_units(units, SIM, models, es, workers=2, executor=ExecutorSettings(kind="ray"))))
    assert one == two == ray
    assert [(r["task"], r["config"], r["key"]) for r in one] == [(u.task, u.config.name, u.key) for u in units]


def test_goal_round_takes_every_mask_as_target_and_counts_actions(tiny_checkpoints):
    es = _settings()
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], tiny_checkpoints["pushnet"], 16)
    results = list(run_units(task_units("goal", _configs(), es), SIM, models, es))
    by = {r["config"]: r for r in results}
    with_push, without = by["epg"]["episodes"], by["epg_no_push"]["episodes"]
    # the same targets (same scene, same masks) for both configurations, each an object of the scene
    assert [e["object"] for e in with_push] == [e["object"] for e in without] and len(without) >= 1
    for e in without:  # never pushes: one grasp per target (or the target is lost), score from the first look
        assert e["pushes"] == 0 and e["actions"] == e["grasps"] == 1
    for e in with_push:  # tau = 1: pushes to the limit unless the target is lost or nothing can be pushed
        assert e["pushes"] <= 2 and e["actions"] == e["pushes"] + e["grasps"]
        assert e["lost"] == (e["grasps"] == 0)
    s = summarize("goal", results)
    assert s["epg_no_push"]["4"]["me"]["rate"] == 1.0
    assert s["epg"]["4"]["targets"] == len(with_push)
    assert s["epg"]["4"]["gsr"]["count"] == sum(e["success"] for e in with_push)


def test_clearing_counts_agree_with_the_end_reason(tiny_checkpoints):
    """In the simulator, with the nets: each episode's counts are those its end reason implies (each end condition
    on a scene built to trigger it: tests/evaluation/test_clearing.py)."""
    es = _settings()
    limit = es.clearing_actions_per_object * 4
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], tiny_checkpoints["pushnet"], 16)
    for r, config in zip(run_units(task_units("clearing", _configs(), es), SIM, models, es), _configs(), strict=True):
        assert r["removed"] == r["successes"] <= r["grasps"]  # a successful grasp removes one object
        assert r["removed"] + r["fallen"] + r["left"] == 4 and r["actions"] == r["grasps"] + r["pushes"]
        # tau 1: never a grasp before push.max pushes since the last one (none without PushNet)
        assert r["pushes"] <= config.max_pushes * (r["grasps"] + 1)
        assert (r["end"] == "cleared") == (r["left"] == 0)
        if r["end"] == "action limit":
            assert r["actions"] == limit
        elif r["end"] == "failures":
            assert r["grasps"] - r["successes"] >= es.clearing_max_failures and r["actions"] < limit
        else:
            assert r["end"] in ("cleared", "nothing visible", "only failed masks left") and r["actions"] <= limit
        if config.max_pushes:  # these untrained nets at tau 1 push twice before each grasp, to the limit
            assert r["end"] == "action limit" and r["pushes"] == 6 and r["grasps"] == 2


def test_an_evaluation_on_a_folder_of_own_objects(tiny_checkpoints, tmp_path):
    """``evaluate.objects`` = a folder: the scenes are made of those objects only."""
    box = [(x, y, z) for x in (0, 3) for y in (0, 5) for z in (0, 4)]
    faces = "".join(f"f {a} {b} {c}\n" for a, b, c in ((1, 2, 4), (1, 4, 3), (5, 7, 8), (5, 8, 6), (1, 5, 6),
                                                        (1, 6, 2), (3, 4, 8), (3, 8, 7), (1, 3, 7), (1, 7, 5),
                                                        (2, 6, 8), (2, 8, 4)))
    for name, k in (("a", 1.0), ("b", 2.0)):
        (tmp_path / f"{name}.obj").write_text("".join(f"v {x * k} {y} {z}\n" for x, y, z in box) + faces)
    es = _settings(objects=str(tmp_path), masks=("sim",))
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], tiny_checkpoints["pushnet"], 16)
    from epg.evaluation import tasks

    results = list(run_units(task_units("goal", [Config("epg_no_push", "sim", 0, 0.5)], es), SIM, models, es))
    assert results[0]["episodes"]  # targets were found in a pile of the folder's objects
    tasks._init_worker(SIM, models, es)  # look at the scene the worker built
    ctx = tasks._CTX.pop("ctx")
    ctx.sim.reset_scene(4, tasks.scene_seed(0, 4, 0, 0), ctx.eval_settings.objects)
    assert {o.spec.name for o in ctx.sim.objects.values()} <= {"a", "b"}
    ctx.sim.close()


def test_constrained_targets_cannot_be_grasped_without_a_push(tiny_checkpoints):
    es = _settings(constrained_cases=(1, 3), constrained_iterations=2)
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], None, 16)
    units = task_units("constrained", [Config("epg_no_push", "sim", 0, 0.5)], es)
    results = list(run_units(units, SimSettings(), models, es))
    assert len(results) == 4 and not any(r["success"] for r in results)
    assert all(r["pushes"] == 0 and r["grasps"] == 1 for r in results)


def test_push_gain_pairs_the_same_targets():
    def rec(config, successes):
        return {"config": config, "key": 10, "seed": 0, "round": 0,
                "episodes": [{"object": i + 1, "success": s} for i, s in enumerate(successes)]}

    g = push_gain([rec("epg", [1, 1, 1, 0, 1]), rec("epg_no_push", [1, 0, 0, 0, 1])])["10"]
    assert g["gain"] == pytest.approx(0.4) and g["only_with_push"] == 2 and g["only_without_push"] == 0
    assert g["ci95"][0] < 0.4 < g["ci95"][1] and g["sign_test_p"] == pytest.approx(0.5)
    lo, hi = newcombe(50, 100, 50, 100)
    assert lo < 0 < hi and lo == pytest.approx(-hi)


class FixedGrasp:
    """A grasp module with a fixed score: the decision rule's branches, without nets."""

    def __init__(self, score):
        self.s = score

    def propose(self, height, labels, target):
        rows, cols = np.nonzero(labels == target)
        if not len(rows):
            return None
        return GraspChoice(0.0, 0.0, 0.0, (0, int(rows[0]), int(cols[0])), 0.5)

    def score(self, height, labels, target, choice):
        return self.s


def _scene():
    h = np.zeros((SIZE, SIZE), np.float32)
    lab = np.zeros((SIZE, SIZE), np.uint8)
    h[12:18, 12:18], lab[12:18, 12:18] = 0.03, 1  # the target
    h[12:18, 19:25], lab[12:18, 19:25] = 0.03, 2  # a neighbour to push
    return h, lab


def test_the_decision_rule(tiny_checkpoints):
    from epg.models.checkpoint import load_checkpoint

    pushnet = load_checkpoint(tiny_checkpoints["pushnet"])[0]
    space, h, lab = SIM.action_space, *_scene()
    rule = lambda score, net=pushnet: PushGraspPolicy(FixedGrasp(score), net, space, 0.1, 0.8, 2)  # noqa: E731
    assert rule(0.9).decide(h, lab, 1).reason == "score >= tau"
    d = rule(0.3).decide(h, lab, 1)
    assert d.kind == "push" and d.push is not None and d.score == 0.3
    assert rule(0.3).decide(h, lab, 1, pushes_done=2).reason == "push limit"
    assert rule(0.3, None).decide(h, lab, 1).kind == "grasp"
    assert rule(0.3).decide(h, lab, 3).kind == "none"
    # excluding every candidate the rule just tried leaves nothing to push: it grasps
    from epg.policy.pushing import push_candidates

    cands = push_candidates(h, lab == 1, space, 0.1)
    every = {tuple(int(i) for i in ix) for ix in np.argwhere(cands)}
    again = rule(0.3).decide(h, lab, 1, exclude=every)
    assert again.kind == "grasp" and again.reason == "no push candidate"
    assert rule(0.3).decide(h, lab, 1, exclude={d.push.index}).push.index != d.push.index


def test_the_rule_grasps_at_a_score_equal_to_tau(tiny_checkpoints):
    """"grasp if the score is at least tau" (epg.policy.decision): at score == tau it grasps, just below it pushes."""
    from epg.models.checkpoint import load_checkpoint

    pushnet = load_checkpoint(tiny_checkpoints["pushnet"])[0]
    space, h, lab = SIM.action_space, *_scene()
    for tau in (0.8, 0.5, 1.0):
        at = PushGraspPolicy(FixedGrasp(tau), pushnet, space, 0.1, tau, 2).decide(h, lab, 1)
        assert (at.kind, at.reason, at.score) == ("grasp", "score >= tau", tau)
        below = PushGraspPolicy(FixedGrasp(np.nextafter(tau, 0.0)), pushnet, space, 0.1, tau, 2).decide(h, lab, 1)
        assert (below.kind, below.reason) == ("push", "score < tau")
    at_zero = PushGraspPolicy(FixedGrasp(0.0), pushnet, space, 0.1, 0.0, 2).decide(h, lab, 1)
    assert at_zero.kind == "grasp" and at_zero.reason == "score >= tau"


def test_bad_evaluation_settings_say_which_key():
    with pytest.raises(ValueError, match="evaluate.masks"):
        EvalSettings(masks=("sam2",)).validate()
    with pytest.raises(ValueError, match="evaluate.objects"):
        EvalSettings(objects="/no/such/folder").validate()
    paper = EvalSettings(targets_per_seed=300)  # the paper's protocol
    assert paper.rounds(10) == 30 and paper.rounds(25) == 12 and EvalSettings().rounds(10) == 5


def test_negative_keys_are_named():
    with pytest.raises(ValueError, match=r"evaluate.seed must be >= 0 \(got -1\)"):
        EvalSettings(seed=-1).validate()
    with pytest.raises(ValueError, match="evaluate.pictures"):
        EvalSettings(pictures=-2).validate()


def test_every_other_row_runs_through_the_same_loop_and_does_not_depend_on_the_workers(tiny_checkpoints, tmp_path):
    """Goal and clearing units in one list (one pool for both)."""
    import torch

    from epg.baselines.nets import BaselineNets
    from epg.baselines.network import QNetSettings

    torch.manual_seed(0)
    small = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)
    xu = BaselineNets("xu2021", True, small).save(tmp_path / "xu.pt")
    wang = BaselineNets("wang2022", False, small).save(tmp_path / "wang.pt")
    loader = find("xu2021").nets[0].loader  # the registry's loader of a baseline's checkpoint
    baselines = (("xu2021", str(xu), loader), ("wang2022", str(wang), loader))
    # the pushnet stands for the one our bandit trains against Wang's grasp (the "wang_grasp_epg_push" row)
    models = Models(tiny_checkpoints["graspnet"], tiny_checkpoints["criticnet"], tiny_checkpoints["pushnet"], 16,
                    baselines)
    # threshold 1 (no untrained Q reaches it): the rows push to the limit, so their push nets act too
    configs = [Config(m, "sim", 2, 1.0, 0.12, m) for m in ("xu2021", "wang2022", "wang_grasp_epg_push",
                                                            "epg_grasp_wang_push")]
    es = _settings(masks=("sim",))
    units = [u for task in ("goal", "clearing") for u in task_units(task, configs, es)]
    one = _strip(list(run_units(units, SIM, models, es, workers=1)))
    two = _strip(list(run_units(units, SIM, models, es, workers=2)))
    assert one == two and {r["config"] for r in one} == {c.name for c in configs}
    for task in ("goal", "clearing"):  # the rows push in each task (threshold 1)
        mine = [r for r, u in zip(one, units, strict=True) if u.task == task]
        assert sum(e["pushes"] for r in mine for e in (r.get("episodes") or [r])) > 0, task
