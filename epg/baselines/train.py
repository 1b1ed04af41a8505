"""Training the baselines in our simulator: Xu et al. 2021's three stages (arXiv 2103.05405, Sec. III-A to III-C),
with Wang et al. 2022's changes (arXiv 2203.02511, Sec. III-A) for ``wang2022``.

One step is one simulated action (a grasp or a push), so ``baselines.steps`` is the simulator budget.

- **Grasp stage** (Xu III-A): one grasp per episode on a random goal; reward 1 when the goal is lifted. Goal
  relabelling: a grasp that lifts another object is stored a second time with that object as the goal and reward 1.
  Both choose among grasps on the goal (the grasp Q multiplied by the goal mask), Wang as its public code does
  in every stage (main branch of Kamalnl92/Self-Supervised-Learning-for-pushing-and-grasping); its paper's
  relaxation (Sec. III-A: act on the peak of all Q values in training) is ``baselines.wang_relaxed_grasp``. Xu's
  nets read the goal mask as an input channel; Wang's, as its code, do not (goal-agnostic nets; the paper's
  "Ours (mask)" variant is ``baselines.wang_goal_input``), and get no relabelled samples (the same input with
  the opposite label).
- **Push stage** (Xu III-B): the grasp net is frozen and acts as the discriminator. Up to ``max_pushes`` pushes
  while the goal's best grasp Q is under the threshold, then a grasp. A push earns +0.5 when it raised the goal's
  best grasp Q by more than ``push_gain_margin`` and moved something, -0.5 when nothing moved, else 0 (Xu Eq. 5 and
  Wang Eqs. 1-3 without Xu's occupancy term). Its Q target adds ``gamma`` times the goal's best grasp Q after it.
- **Alternating stage** (Xu III-C): the same episodes, the learning net switching every ``alternate_every`` actions.

A scene is replaced when fewer than two objects are left, no goal is visible, or ``stale_actions`` actions in a
row changed nothing (VPG's restart rule).

Simplifications (stated in the README's differences): a push's future value is the grasp Q after it (VPG takes the
max over both nets); exact simulator masks; Xu's push and grasp stages use 5 and 10 objects, here every scene draws
``min_objects``-``max_objects``; one prioritised replay sample per update, drawn in proportion to its last error;
no pretrained goal-agnostic net guides the grasp stage's exploration (Xu's code), epsilon-greedy throughout.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import GoalQNet
from epg.baselines.settings import BaselineSettings
from epg.policy.episodes import STILL_OBJECT_M, mask_of  # as in step 2's episodes
from epg.policy.grasping import best_grasp_in_mask
from epg.policy.pushing import push_candidates

MIN_MASK_PX = 10  # goals are masks of at least this many pixels (as in collection)


@dataclass
class Sample:
    height: np.ndarray  # (H, W) metres
    goal: np.ndarray  # (H, W) bool: the goal's mask (what the net's goal channel shows, for Xu)
    action: tuple[int, int, int]  # channel, row, col of the map
    target: float  # the Q target
    priority: float = 1.0


class QLearner:
    """Huber regression of Q(chosen action) on its target; a batch is the new sample(s) plus one drawn from the
    net's replay in proportion to its last absolute error (Xu's prioritised replay, simplified)."""

    def __init__(self, nets: BaselineNets, space: ActionSpace, s: BaselineSettings, rng: np.random.Generator):
        self.nets, self.space, self.rng = nets, space, rng
        self.opt = {kind: torch.optim.Adam(getattr(nets, kind).parameters(), lr=s.lr, weight_decay=s.weight_decay,
                                           betas=(0.9, 0.99)) for kind in ("grasp", "push")}
        self.replay = {kind: deque(maxlen=s.replay_size) for kind in ("grasp", "push")}

    def update(self, kind: str, new: list[Sample]) -> float:
        replay = self.replay[kind]
        batch = list(new)
        if replay:
            p = np.array([r.priority for r in replay]) + 1e-3
            batch.append(replay[int(self.rng.choice(len(replay), p=p / p.sum()))])
        replay.extend(new)
        net: GoalQNet = getattr(self.nets, kind)
        step = self.space.grasp_step_rad if kind == "grasp" else self.space.push_step_rad
        h = torch.from_numpy(np.stack([b.height for b in batch]).astype(np.float32))
        g = torch.from_numpy(np.stack([self.nets.goal_channel(b.goal) for b in batch]).astype(np.float32))
        k, r, c = (torch.tensor(v) for v in zip(*(b.action for b in batch), strict=True))
        net.train()
        q = net(GoalQNet.inputs(h, g), k.to(torch.float32) * step)[torch.arange(len(batch)), r, c]
        y = torch.tensor([b.target for b in batch], dtype=q.dtype)
        loss = torch.nn.functional.smooth_l1_loss(q, y)
        self.opt[kind].zero_grad(set_to_none=True)
        loss.backward()
        self.opt[kind].step()
        net.eval()
        for b, err in zip(batch, (q.detach() - y).abs().tolist(), strict=True):
            b.priority = err
        return float(loss.detach())


def _random_index(rng: np.random.Generator, allowed: np.ndarray) -> tuple[int, int, int]:
    flat = np.flatnonzero(allowed)
    return tuple(int(v) for v in np.unravel_index(int(flat[rng.integers(len(flat))]), allowed.shape))


def _argmax_index(q: np.ndarray, allowed: np.ndarray) -> tuple[int, int, int]:
    flat = np.flatnonzero(allowed)
    return tuple(int(v) for v in np.unravel_index(int(flat[np.argmax(q.reshape(-1)[flat])]), q.shape))


class BaselineTrainer:
    """Runs the stages in the simulator; ``run()`` returns one row per action."""

    def __init__(self, sim, nets: BaselineNets, s: BaselineSettings, push_distance_m: float, reach_m: float,
                 rng: np.random.Generator, masks):
        self.sim, self.nets, self.s, self.space = sim, nets, s, sim.space
        self.push_distance_m, self.reach_m, self.rng, self.masks = push_distance_m, reach_m, rng, masks
        self.learner = QLearner(nets, self.space, s, np.random.default_rng(rng.integers(2**31)))
        # Wang's paper (Sec. III-A) acts on the peak of all grasp Q values in training; its code on the goal's mask
        self.relaxed = nets.method == "wang2022" and s.wang_relaxed_grasp
        self.stale = 0  # actions in a row that changed nothing
        self._maps: tuple[bytes, np.ndarray] | None = None  # the last grasp maps (the scene after a push is the
        # scene of the next decision; the grasp net does not learn in between)

    def _grasp_maps(self, height: np.ndarray, goal: np.ndarray) -> np.ndarray:
        key = height.tobytes() + np.packbits(goal).tobytes()
        if self._maps is None or self._maps[0] != key:
            self._maps = (key, self.nets.grasp_maps(height, goal, self.space))
        return self._maps[1]

    def _new_scene(self) -> None:
        n = int(self.rng.integers(self.s.min_objects, self.s.max_objects + 1))
        self.sim.reset_scene(n, seed=int(self.rng.integers(2**31)), split="train")

    def _goal(self, obs, labels) -> int:
        """A random object with a mask of at least MIN_MASK_PX pixels (its simulator id), 0 if none."""
        ids = [k for k in self.sim.objects if (mask_of(labels, obs.label, k) and
                                              (labels == mask_of(labels, obs.label, k)).sum() >= MIN_MASK_PX)]
        return int(self.rng.choice(ids)) if ids else 0

    def run(self, on_step: Callable[[dict], None] | None = None) -> list[dict]:
        s, history, t0 = self.s, [], time.time()
        bar = tqdm(total=s.steps, desc=f"train_baseline {self.nets.method}", unit="action", dynamic_ncols=True)
        self._new_scene()
        while len(history) < s.steps:
            obs = self.sim.observe()
            labels = self.masks.labels(obs)
            obj = self._goal(obs, labels)
            if not obj or len(self.sim.objects) < 2 or self.stale >= s.stale_actions:
                self._new_scene()
                self.stale = 0
                continue
            for row in self._episode(obj, obs, labels, s.steps - len(history)):
                row["wall_s"] = time.time() - t0
                history.append(row)
                if on_step is not None:
                    on_step(row)
                bar.update(1)
                grasps = [h for h in history[-100:] if h["kind"] == "grasp"]
                bar.set_postfix(stage=row["stage"], goal_grasp=f"{np.mean([h['success'] for h in grasps]):.2f}"
                                if grasps else "-")
        bar.close()
        return history

    def _episode(self, obj: int, obs, labels, budget: int):
        """One goal: pushes while its grasp looks poor (not in the grasp stage), then one grasp."""
        s, space, pushes = self.s, self.space, 0
        while budget > 0:
            step = s.steps - budget
            stage, eps = s.stage(step), s.epsilon(step)
            target = mask_of(labels, obs.label, obj)
            if not target:
                return  # the goal left the view
            goal = labels == target
            gq = self._grasp_maps(obs.height_m, goal)
            best = best_grasp_in_mask(gq, goal, space)
            cands = push_candidates(obs.height_m, goal, space, self.push_distance_m, reach_m=self.reach_m)
            if stage == "grasp" or best.q >= s.grasp_q_threshold or pushes >= s.max_pushes or not cands.any():
                yield self._grasp(obj, obs, labels, goal, gq, stage, eps)
                return
            row, obs, labels = self._push(obj, obs, labels, goal, best.q, cands, stage, eps)
            pushes, budget = pushes + 1, budget - 1
            yield row

    def _grasp(self, obj: int, obs, labels, goal: np.ndarray, gq: np.ndarray, stage: str, eps: float) -> dict:
        allowed = np.broadcast_to((labels > 0) if self.relaxed else goal, gq.shape)
        explored = bool(self.rng.random() < eps)
        k, r, c = _random_index(self.rng, allowed) if explored else _argmax_index(gq, allowed)
        x, y, th = self.space.grasp_index_to_pose(k, r, c)
        res = self.sim.grasp(float(x), float(y), float(th), target=obj, obs=obs, execute=True)
        samples = [Sample(obs.height_m, goal, (k, r, c), float(res.success))]
        # goal relabelling: the lifted object was the goal of this grasp (a goal-agnostic net sees the same input
        # for both goals, so for it the sample would contradict the first)
        if res.lifted and not res.success and self.nets.goal_input:
            lifted = mask_of(labels, obs.label, res.lifted)
            if lifted:
                samples.append(Sample(obs.height_m, labels == lifted, (k, r, c), 1.0))
        self.stale = 0 if res.lifted else self.stale + 1
        learn = stage in ("grasp", "alternate_grasp")
        loss = self.learner.update("grasp", samples) if learn else float("nan")
        if learn:
            self._maps = None  # the grasp net changed
        return {"stage": stage, "kind": "grasp", "success": float(res.success), "lifted_any": float(bool(res.lifted)),
                "reward": float(res.success), "q": float(gq[k, r, c]), "loss": loss, "epsilon": eps,
                "explored": float(explored)}

    def _push(self, obj: int, obs, labels, goal: np.ndarray, q_before: float, cands: np.ndarray, stage: str,
              eps: float):
        explored = bool(self.rng.random() < eps)
        if explored:
            k, r, c = _random_index(self.rng, cands)
        else:
            k, r, c = _argmax_index(self.nets.push_maps(obs.height_m, goal, self.space), cands)
        x, y, th = self.space.push_index_to_pose(k, r, c)
        res = self.sim.push(float(x), float(y), float(th), obs=obs)
        for gone in res.left_workspace:
            self.sim.remove_object(gone)
        moved = not res.blocked and max(res.moved_m.values(), default=0.0) >= STILL_OBJECT_M
        self.stale = 0 if moved else self.stale + 1
        obs2 = self.sim.observe()
        labels2 = self.masks.labels(obs2)
        t2 = 0 if obj not in self.sim.objects else mask_of(labels2, obs2.label, obj)
        q_after = 0.0
        if t2:
            q_after = best_grasp_in_mask(self._grasp_maps(obs2.height_m, labels2 == t2), labels2 == t2, self.space).q
        reward = -0.5 if not moved else (0.5 if q_after - q_before > self.s.push_gain_margin else 0.0)
        sample = Sample(obs.height_m, goal, (k, r, c), reward + self.s.gamma * q_after)
        learn = stage in ("push", "alternate_push")
        loss = self.learner.update("push", [sample]) if learn else float("nan")
        row = {"stage": stage, "kind": "push", "success": float("nan"), "lifted_any": float("nan"),
               "reward": reward, "q": q_before, "q_gain": q_after - q_before, "loss": loss, "epsilon": eps,
               "explored": float(explored)}
        return row, obs2, labels2
