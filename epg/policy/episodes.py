"""The push-episode environment of step 2 (paper Sec. III-C, Fig. 3), shared by training and evaluation:
scenes, targets whose imagined grasp fails, pushes, rewards.

The paper's episode logic: a scene is initialised and segmented; for each mask in turn the Grasp Imagination
Module simulates the grasp module's grasp (and restores the scene) until one fails; that mask is the target of a
push episode. Each push is followed by a new imagined grasp; the reward is 1 if it succeeds, else the change in
the grasp score. The episode ends on an imagined success or after ``max_pushes``; then the next mask (in the
scene as the pushes left it); a new scene when all masks are done.

Edge cases the paper leaves open, as done here:
- the target pushed out of the workspace, or hidden so that it has no mask: no grasp, score 0, so the reward is
  minus the score before; the episode ends;
- a push that moves nothing (blocked at the start, or no object moved 1 mm): the scene is unchanged, so the
  imagined grasp is not simulated again: reward 0; it counts as a push;
- objects pushed off the table (out of the workspace) are taken out of the scene: they cannot come back.
Masks are tracked across a push through the simulator's object id (exact masks keep their ids; with depth-only
masks the target is the mask covering most of the object).
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass, field

import numpy as np

from epg.action_space import ActionSpace
from epg.policy.imagination import GraspImagination, ImaginedGrasp, push_reward
from epg.policy.pushing import PushChoice, push_candidates
from epg.sim.camera import Observation

NO_GRASP = ImaginedGrasp(None, 0.0, False, 0)
# Did an action change the scene? Two tests, one threshold each (the bandit, the baselines' training, evaluation):
STILL_OBJECT_M = 0.001  # a push after which no object's centre moved this much (PushResult.moved_m) moved nothing
STILL_HEIGHT_M = 0.002  # an action after which no height-map pixel changed by this much left the scene as it was


def unchanged(before: np.ndarray, after: np.ndarray, tol_m: float = STILL_HEIGHT_M) -> bool:
    """Whether an action (a push, a failed grasp) left the height map as it was (no pixel changed by ``tol_m``)."""
    return bool(np.abs(after - before).max() < tol_m)


def futile_after(futile: frozenset, action: Hashable, before: np.ndarray, after: np.ndarray) -> frozenset:
    """The actions not to choose again after ``action`` (a push-map index; for clutter clearing also a failed
    grasp's mask) took height map ``before`` to ``after``: ``futile`` and this action if it left the scene as it
    was, none once something moved. The bandit, the push-gain check and the evaluation's rule (every row's) pass
    the pushes to ``push_candidates(exclude=...)``: those rules are deterministic on an unchanged scene, so a greedy
    one would otherwise repeat a push that moved nothing to its limit. The baselines' own online training
    (``epg.baselines.train``) keeps its originals' rule and does not exclude."""
    return futile | {action} if unchanged(before, after) else frozenset()


def kept_if_unchanged(tried: frozenset, before: np.ndarray, after: np.ndarray) -> frozenset:
    """What was tried to no effect on this scene (``tried``), after an action that took height map ``before`` to
    ``after``: kept if the scene is as it was, forgotten once something moved (clutter clearing keeps its futile
    pushes and its failed masks this way)."""
    return tried if unchanged(before, after) else frozenset()


@dataclass
class Episode:
    """One target's push episode, as it stands before its next push."""

    object_id: int  # the simulator's id of the target (what tracking follows)
    obs: Observation
    labels: np.ndarray  # the mask source's label image of obs
    target: int  # the target's id in ``labels``
    before: ImaginedGrasp  # the imagined grasp on the current scene
    pushes: int = 0
    done: bool = False
    history: list = field(default_factory=list)  # (PushChoice, reward, ImaginedGrasp after, height after) per push
    start: tuple = ()  # (height, labels, target) before the first push, for pictures
    futile: frozenset = frozenset()  # pushes that left the current scene as it was (see ``futile_after``)

    def __post_init__(self) -> None:
        if not self.start:
            self.start = (self.obs.height_m, self.labels, self.target)

    def candidates(self, space: ActionSpace, push_distance_m: float, reach_m: float) -> np.ndarray:
        """The candidate pushes around the target on the current scene, less those that moved nothing on it
        (``futile``): what the bandit and the push-gain check choose from."""
        return push_candidates(self.obs.height_m, self.labels == self.target, space, push_distance_m,
                               reach_m=reach_m, exclude=self.futile)


@dataclass
class Transition:
    height: np.ndarray  # (H, W) before the push
    labels: np.ndarray  # (H, W) mask labels before the push
    target: int
    action: tuple[int, int, int]  # push-map index (channel, row, col)
    reward: float


def mask_of(labels: np.ndarray, sim_labels: np.ndarray, object_id: int) -> int:
    """The id in ``labels`` of the mask covering most of the simulator's object ``object_id`` (0: not visible)."""
    on = sim_labels == object_id
    if not on.any():
        return 0
    ids, counts = np.unique(labels[on], return_counts=True)
    keep = ids > 0
    return int(ids[keep][np.argmax(counts[keep])]) if keep.any() else 0


class PushEpisodes:
    def __init__(self, sim, imagination: GraspImagination, mask_source, max_pushes: int, min_objects: int,
                 max_objects: int, split: str, rng: np.random.Generator, remove_fallen: bool = True):
        """``remove_fallen=False`` keeps objects pushed off the table in the simulation (they stay out of view),
        so that saved states stay restorable (evaluation restores one initial state per target)."""
        self.sim, self.imagination, self.masks = sim, imagination, mask_source
        self.remove_fallen = remove_fallen
        self.max_pushes, self.min_objects, self.max_objects, self.split = max_pushes, min_objects, max_objects, split
        self.rng = rng
        self._queue: list[int] = []
        self.scenes = 0
        self.imagined: list[tuple] = []  # (height, labels, target, GraspChoice, success) for CriticNet fine-tuning

    def _observe(self) -> tuple[Observation, np.ndarray]:
        obs = self.sim.observe()
        return obs, self.masks.labels(obs)

    def _imagine(self, obs: Observation, labels: np.ndarray, target: int) -> ImaginedGrasp:
        if not target:
            return NO_GRASP
        g = self.imagination.imagine(target, obs, labels)
        if g.choice is not None:
            self.imagined.append((obs.height_m, labels, target, g.choice, g.success))
        return g

    def new_scene(self, n_objects: int | None = None, seed: int | None = None) -> None:
        n = n_objects or int(self.rng.integers(self.min_objects, self.max_objects + 1))
        self.sim.reset_scene(n, seed=int(self.rng.integers(2**31)) if seed is None else seed, split=self.split)
        self._queue = sorted(self.sim.objects)
        self.scenes += 1

    def episode_for(self, object_id: int) -> Episode | None:
        """An episode for this object in the current scene if its imagined grasp fails (else None)."""
        obs, labels = self._observe()
        target = mask_of(labels, obs.label, object_id)
        if not target:
            return None
        before = self._imagine(obs, labels, target)
        return None if before.success else Episode(object_id, obs, labels, target, before, done=self.max_pushes == 0)

    def next_episode(self, max_scenes: int = 1000) -> Episode:
        """The next target whose imagined grasp fails (new scenes as needed)."""
        for _ in range(max_scenes * 40):
            if not self._queue:
                self.new_scene()
            obj = self._queue.pop(0)
            if obj in self.sim.objects:
                ep = self.episode_for(obj)  # None: fully hidden, or its imagined grasp already succeeds
                if ep is not None:
                    return ep
        raise RuntimeError(f"no target with a failing imagined grasp in {max_scenes} scenes")

    def push(self, ep: Episode, choice: PushChoice) -> Transition:
        """Execute the push, imagine the grasp again, reward it; ``ep`` moves on (``ep.done`` when it ends)."""
        if ep.done:
            raise RuntimeError("push on a finished episode")
        result = self.sim.push(choice.x, choice.y, choice.theta, obs=ep.obs)
        if result.blocked or max(result.moved_m.values(), default=0.0) < STILL_OBJECT_M:
            return self._record(ep, choice, ep.obs, ep.labels, ep.target, ep.before)
        if self.remove_fallen:
            for k in result.left_workspace:
                self.sim.remove_object(k)
        obs, labels = self._observe()
        gone = ep.object_id not in self.sim.objects or ep.object_id in result.left_workspace
        target = 0 if gone else mask_of(labels, obs.label, ep.object_id)
        return self._record(ep, choice, obs, labels, target, self._imagine(obs, labels, target))

    def _record(self, ep: Episode, choice: PushChoice, obs: Observation, labels: np.ndarray, target: int,
                after: ImaginedGrasp) -> Transition:
        reward = push_reward(ep.before, after)
        transition = Transition(ep.obs.height_m, ep.labels, ep.target, choice.index, reward)
        ep.history.append((choice, reward, after, obs.height_m))
        ep.futile = futile_after(ep.futile, choice.index, ep.obs.height_m, obs.height_m)
        ep.pushes += 1
        ep.obs, ep.labels, ep.target, ep.before = obs, labels, target, after
        ep.done = after.success or not target or ep.pushes >= self.max_pushes
        return transition
