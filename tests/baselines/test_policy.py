"""The baselines behind the project's interfaces: grasp module, decision rule, table rows."""

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.policy import QGraspModule, QPushGraspPolicy
from epg.evaluation.tasks import Config
from epg.methods import all_rows, find, resolve

SPACE = ActionSpace(image_size=32)
SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def _nets(goal_input=True):
    torch.manual_seed(0)
    return BaselineNets("xu2021" if goal_input else "wang2022", goal_input, SMALL).eval()


def _scene():
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[12:18, 12:18], labels[12:18, 12:18] = 0.03, 1
    height[12:18, 20:24], labels[12:18, 20:24] = 0.03, 2
    return height, labels


def test_grasp_module_proposes_on_the_targets_mask_and_scores_in_unit_range():
    height, labels = _scene()
    g = QGraspModule(_nets(), SPACE)
    choice = g.propose(height, labels, 2)
    assert labels[choice.index[1], choice.index[2]] == 2
    assert 0.0 <= g.score(height, labels, 2, choice) <= 1.0
    assert g.propose(height, labels, 7) is None  # no such mask


@pytest.mark.parametrize("threshold, push, reason", [(0.0, True, "score >= tau"), (1.0, False, "push limit"),
                                                     (1.0, True, "score < tau")])
def test_the_rule_grasps_above_the_threshold_else_pushes(threshold, push, reason):
    height, labels = _scene()
    nets = _nets()
    policy = QPushGraspPolicy(QGraspModule(nets, SPACE), nets if push else None, SPACE, 0.1, threshold, 5)
    d = policy.decide(height, labels, 1)
    assert d.reason == reason and d.kind == ("push" if reason == "score < tau" else "grasp")
    if d.kind == "push":
        from epg.policy.pushing import push_candidates

        assert push_candidates(height, labels == 1, SPACE, 0.1)[d.push.index]
        assert policy.decide(height, labels, 1, pushes_done=5).reason == "push limit"


def test_clearing_picks_the_mask_with_the_best_grasp():
    height, labels = _scene()
    nets = _nets(goal_input=False)
    g = QGraspModule(nets, SPACE)
    best = QPushGraspPolicy(g, None, SPACE, 0.1, 0.6, 0).best_target(height, labels)
    q = {k: g.propose(height, labels, k).q for k in (1, 2)}
    assert best == max(q, key=q.get)
    assert QPushGraspPolicy(g, None, SPACE, 0.1, 0.6, 0).best_target(np.zeros_like(height), 0 * labels) == 0


def test_every_row_builds_from_its_nets_and_names_a_missing_one(tmp_path):
    xu = _nets().save(tmp_path / "xu.pt")
    wang = _nets(goal_input=False).save(tmp_path / "wang.pt")
    nets = {"xu2021": BaselineNets.load(str(xu)), "wang2022": BaselineNets.load(str(wang)), "graspnet": None,
            "criticnet": None, "critic_crop_px": 16}
    height, labels = _scene()

    def build(method):
        return resolve(find(method).policy)(Config(method, "sim", 5, 0.6, 0.12, method), nets, SPACE, 0.1)

    for method in ("xu2021", "wang2022"):
        assert build(method).decide(height, labels, 1).kind in ("grasp", "push")
    with pytest.raises(ValueError, match="'pushnet'"):
        build("wang_grasp_epg_push")
    with pytest.raises(ValueError, match="graspnet"):
        build("epg_grasp_wang_push")
    with pytest.raises(ValueError, match="unknown method 'resnet'"):
        find("resnet")
    assert set(all_rows()) == {"epg", "epg_non_equi", "xu2021", "wang2022", "wang_grasp_epg_push",
                               "epg_grasp_wang_push"}
