"""The paper's simulated evaluation tasks (Sec. IV-B, Tables I-III), split into units that worker processes run.

A unit is one round of one configuration (a table row) at one object count and seed: a scene drawn from its own
seed, played out with the decision rule of ``epg.policy.decision``. Units share nothing, every draw in a unit comes
from its seed, and results are put back in unit order, so the results do not depend on the number of workers.

Protocols, as done here:
- **Goal-conditioned push-grasp in clutter** (Table I): a round drops ``n`` test objects and segments the initial
  scene; every mask (at least ``MIN_MASK_M2``), with the simulator's object under most of it, is the target
  in turn, each from the initial state (saved once, restored before each target). The policy pushes until the
  grasp score reaches the row's threshold (EPG: the CriticNet score ``train_push`` calibrated to ``push.tau``) or
  ``push.max`` pushes are done, then grasps once; the grasp is a trial that
  is judged (the target lifted) and undone. A target pushed out of view or hidden under others ends its episode as
  a failed attempt ("lost"). GSR = successes / targets (attempts including the lost), ME = grasps / actions.
- **Clutter clearing** (Table II): the same scenes; each step's target is the mask with GraspNet's highest grasp
  score; a grasp that lifts any object takes it out of the scene; objects pushed off the table are taken out and do
  not count as removed. An episode ends when the table is clear, after ``clearing_max_failures`` failed grasps in a
  row, or after ``clearing_actions_per_object x n`` actions (the paper does not state its limit). ``push.max``
  caps the pushes between two grasps (the target is chosen anew at every step, so a per-target count would bound
  nothing). What was tried on the current scene to no effect (a mask whose grasp failed and moved nothing, a
  push that moved nothing) is passed over until something moves, by a push or a grasp (the rule is deterministic
  and would retry it). GSR = successful grasps / grasps, DR = objects removed / objects.
- **Constrained spaces** (Table III; on a real robot in the paper, here on ``epg.sim.constrained``'s eight layouts):
  iteration ``i`` of a case is layout seed ``i`` (rotation, box sizes, gaps); the target is the yellow box.

Mask tracking (the paper tracks with SAM2): after a push the target is the mask covering most of the simulator's
target object: the exact mask keeps its object; a depth-only mask follows the object under it. That association
uses the simulator's object id, which a real robot would not have.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from epg.evaluation.settings import EvalSettings
from epg.execution import ExecutorSettings, run_ordered
from epg.policy.decision import PushGraspPolicy
from epg.policy.episodes import futile_after, kept_if_unchanged, mask_of
from epg.policy.imagination import _sim_label_under
from epg.sim.masks import mask_source

TABLE_SCENES_SEED = 424242  # the evaluation tables' scenes (goal, clearing): never training seeds (collection: 0-based
# SeedSequence streams), never the push-gain check's (epg.evaluation.push_gain.PUSH_GAIN_SCENES_SEED)
MIN_MASK_M2 = 1e-4  # masks under 1 cm^2 (objects almost hidden) are not targets: 10 px at 128 px, as in collection
TASKS = ("goal", "clearing", "constrained", "layouts")
"""The tasks: the paper's three (Tables I-III) and ``layouts``, generated constrained spaces (``epg.sim.layouts``,
its units given by ``pipeline.layouts``' kept layouts)."""


@dataclass(frozen=True)
class Config:
    """One row of a table: how the policy is set up."""

    name: str
    masks: str  # "sim" or "depth"
    max_pushes: int
    tau: float  # the row's grasp threshold (EPG: its calibrated CriticNet score; the baselines': their Q's)
    reach_m: float = 0.12
    method: str = "epg"  # which nets and rule: a row of the methods registry (epg.methods)
    border_occupancy: float | None = None  # push while the goal's border occupancy is above it (the baselines'
    # rule on arranged scenes, ``epg.baselines.occupancy``); None: no such gate


@dataclass(frozen=True)
class Unit:
    task: str
    config: Config
    key: int | str  # object count (goal, clearing), case (constrained) or layout kind (layouts)
    seed: int  # evaluation seed (goal, clearing) or 0
    round: int  # round (goal, clearing), iteration (constrained) or the layout's seed (layouts)
    trace: bool = False  # keep pictures' data of the first pushed episode


@dataclass(frozen=True)
class Models:
    """Checkpoint paths of the policy's nets (loaded once per worker)."""

    graspnet: str | None
    criticnet: str | None
    pushnet: str | None
    critic_crop_px: int
    # the row's other nets: (role, checkpoint path, "module:loader"), the loader as the registry names it
    # (``Net.loader``), resolved by name in the workers: EPG's evaluation never imports baseline code
    baselines: tuple[tuple[str, str, str], ...] = ()

    def absolute(self) -> Models:
        """The same paths made absolute: a Ray worker does not run in the stage's directory."""
        def ab(p: str | None) -> str | None:
            return p if p is None or "://" in p else os.path.abspath(p)

        return replace(self, graspnet=ab(self.graspnet), criticnet=ab(self.criticnet), pushnet=ab(self.pushnet),
                       baselines=tuple((n, ab(p), loader) for n, p, loader in self.baselines))


@dataclass
class Context:
    sim: object
    models: dict
    eval_settings: EvalSettings  # its ``objects`` is the object set of the clutter scenes
    policies: dict = field(default_factory=dict)


def scene_seed(base: int, n_objects: int, seed: int, round_: int) -> int:
    """The scene of (object count, seed, round): shared by every configuration and by goal and clearing."""
    return int(np.random.SeedSequence([TABLE_SCENES_SEED, base, n_objects, seed, round_]).generate_state(1)[0])


def policy_for(ctx: Context, config: Config) -> PushGraspPolicy:
    """The policy of a configuration, built once per worker by its row's builder (``epg.methods``)."""
    if config not in ctx.policies:
        from epg.methods import find, resolve

        build = resolve(find(config.method).policy)
        ctx.policies[config] = build(config, ctx.models, ctx.sim.space, ctx.sim.s.push_distance_m)
    return ctx.policies[config]


# ------------------------------------------------------------------------------------------------------ episodes
def target_episode(sim, policy: PushGraspPolicy, masks, obs, labels: np.ndarray, obj: int,
                   trace: bool = False) -> dict:
    """Push the simulator's object ``obj`` until the rule grasps, then try the grasp (a trial: the caller restores
    the scene). Returns the outcome; with ``trace`` also what its pictures need."""
    start = (obs.height_m, labels, mask_of(labels, obs.label, obj))
    pushes: list[tuple[float, float, float]] = []
    first_score = None
    futile: frozenset = frozenset()  # pushes that left this very scene as it was (see ``futile_after``)
    while True:
        target = 0 if obj not in sim.objects or obj in sim.outside_workspace() else mask_of(labels, obs.label, obj)
        d = policy.decide(obs.height_m, labels, target, len(pushes), futile)
        first_score = d.score if first_score is None else first_score
        if d.kind == "none":
            out = {"success": False, "lost": True, "grasps": 0, "reason": "lost", "grasp": None}
            break
        if d.kind == "grasp":
            r = sim.grasp(d.grasp.x, d.grasp.y, d.grasp.theta, target=obj, obs=obs, execute=False)
            out = {"success": bool(r.success), "lost": False, "grasps": 1, "reason": r.reason,
                   "grasp": (d.grasp.x, d.grasp.y, d.grasp.theta), "decision": d.reason}
            break
        sim.push(d.push.x, d.push.y, d.push.theta, obs=obs)
        pushes.append((d.push.x, d.push.y, d.push.theta))
        before, obs = obs.height_m, sim.observe()
        futile = futile_after(futile, d.push.index, before, obs.height_m)
        labels = masks.labels(obs)
    out.update(object=obj, pushes=len(pushes), actions=len(pushes) + out["grasps"], score_first=first_score,
               score_last=d.score)
    if trace:
        out["trace"] = {"start": start, "pushes": pushes, "end": (obs.height_m, labels, target),
                        "grasp": out["grasp"], "success": out["success"]}
    return out


def min_mask_px(space) -> int:
    return max(1, round(MIN_MASK_M2 / space.pixel_size_m ** 2))


def goal_round(ctx: Context, unit: Unit) -> dict:
    sim, policy, masks = ctx.sim, policy_for(ctx, unit.config), mask_source(unit.config.masks)
    es = ctx.eval_settings
    sim.reset_scene(unit.key, scene_seed(es.seed, unit.key, unit.seed, unit.round), es.objects)
    obs = sim.observe()
    labels = masks.labels(obs)
    targets: list[int] = []
    ids, counts = np.unique(labels[labels > 0], return_counts=True)
    for k in ids[counts >= min_mask_px(sim.space)]:
        obj = _sim_label_under(obs.label, labels == k)
        if obj and obj not in targets:
            targets.append(obj)
    state = sim.save_state()
    episodes, traced = [], not unit.trace
    try:
        for i, obj in enumerate(targets):
            if i:
                sim.restore_state(state)
            ep = target_episode(sim, policy, masks, obs, labels, obj, trace=not traced)
            if "trace" in ep and (ep["pushes"] or i == len(targets) - 1):
                traced = True  # keep the first episode with pushes (or the last one if none pushed)
            elif "trace" in ep:
                del ep["trace"]
            episodes.append(ep)
    finally:
        sim.release_state(state)
    return {"episodes": episodes, "redraws": sim.redraws}


def clearing_round(ctx: Context, unit: Unit) -> dict:
    sim, policy, masks = ctx.sim, policy_for(ctx, unit.config), mask_source(unit.config.masks)
    es = ctx.eval_settings
    n = unit.key
    sim.reset_scene(n, scene_seed(es.seed, n, unit.seed, unit.round), es.objects)
    start = sim.observe().height_m if unit.trace else None
    c = dict(objects=n, removed=0, grasps=0, successes=0, pushes=0, fallen=0, actions=0)
    fails = since_grasp = 0
    # what was tried on this very scene to no effect, both forgotten as soon as anything moves (``futile_after``,
    # ``kept_if_unchanged``):
    futile: frozenset = frozenset()  # pushes that moved nothing
    failed_here: frozenset = frozenset()  # masks whose grasp failed and moved nothing (the rule is deterministic:
    # it would choose the same grasp again and fail again)
    end = "action limit"
    while c["actions"] < es.clearing_actions_per_object * n:
        if fails >= es.clearing_max_failures:
            end = "failures"
            break
        gone = sim.outside_workspace()
        for k in gone:
            sim.remove_object(k)
        c["fallen"] += len(gone)
        if not sim.objects:
            end = "cleared"
            break
        obs = sim.observe()
        labels = masks.labels(obs)
        choosable = np.where(np.isin(labels, list(failed_here)), 0, labels) if failed_here else labels
        target = policy.best_target(obs.height_m, choosable, min_mask_px(sim.space))
        if not target:
            end = "nothing visible" if not failed_here else "only failed masks left"
            break
        d = policy.decide(obs.height_m, labels, target, since_grasp, futile)
        c["actions"] += 1
        if d.kind == "push":
            sim.push(d.push.x, d.push.y, d.push.theta, obs=obs)
            c["pushes"] += 1
            since_grasp += 1
            after = sim.observe().height_m
            futile = futile_after(futile, d.push.index, obs.height_m, after)
            failed_here = kept_if_unchanged(failed_here, obs.height_m, after)
            continue
        r = sim.grasp(d.grasp.x, d.grasp.y, d.grasp.theta, target=None, obs=obs, execute=True)
        c["grasps"] += 1
        since_grasp = 0
        if r.success:  # an object left the scene: nothing tried on it holds any more
            c["successes"] += 1
            c["removed"] += 1
            fails = 0
            futile = failed_here = frozenset()
        else:
            fails += 1
            after = sim.observe().height_m
            futile = kept_if_unchanged(futile, obs.height_m, after)
            failed_here = futile_after(failed_here, target, obs.height_m, after)
    gone = sim.outside_workspace()  # what the last action pushed or knocked off the table
    for k in gone:
        sim.remove_object(k)
    c["fallen"] += len(gone)
    c["end"] = "cleared" if not sim.objects else end
    c["left"] = len(sim.objects)
    if unit.trace:
        c["trace"] = {"start": start, "end": sim.observe().height_m, "removed": c["removed"], "end_reason": c["end"]}
    return c


def constrained_iteration(ctx: Context, unit: Unit) -> dict:
    from epg.sim.constrained import constrained_case

    sim, policy, masks = ctx.sim, policy_for(ctx, unit.config), mask_source(unit.config.masks)
    case = constrained_case(unit.key, unit.round, sim.space.center_xy)
    sim.load_layout(case.placements)
    obs = sim.observe()
    ep = target_episode(sim, policy, masks, obs, masks.labels(obs), 1, trace=unit.trace)
    ep.update(case=unit.key, iteration=unit.round)
    return ep


def layout_iteration(ctx: Context, unit: Unit) -> dict:
    """One generated constrained space (kind ``unit.key``, seed ``unit.round``): the same episode as a case."""
    from epg.sim.layouts import generated_layout

    sim, policy, masks = ctx.sim, policy_for(ctx, unit.config), mask_source(unit.config.masks)
    sim.load_layout(generated_layout(unit.key, unit.round, sim.space.center_xy).placements)
    obs = sim.observe()
    ep = target_episode(sim, policy, masks, obs, masks.labels(obs), 1, trace=unit.trace)
    ep.update(case=unit.key, iteration=unit.round)
    return ep


RUNNERS = {"goal": goal_round, "clearing": clearing_round, "constrained": constrained_iteration,
           "layouts": layout_iteration}


# ------------------------------------------------------------------------------------------------------- workers
_CTX: dict = {}


def _init_worker(sim_settings, models: Models, eval_settings: EvalSettings) -> None:
    import torch

    from epg.methods import resolve
    from epg.models.checkpoint import load_for_inference
    from epg.sim.env import PushGraspSim

    torch.set_num_threads(1)  # one thread per worker, also in-process: results must not depend on the workers
    nets = {"critic_crop_px": models.critic_crop_px}
    for name in ("graspnet", "criticnet", "pushnet"):
        path = getattr(models, name)
        nets[name] = load_for_inference(path) if path else None
    for role, path, loader in models.baselines:
        nets[role] = resolve(loader)(path)
    _CTX["ctx"] = Context(PushGraspSim(sim_settings), nets, eval_settings)


def _run(unit: Unit) -> dict:
    out = RUNNERS[unit.task](_CTX["ctx"], unit)
    out.update(task=unit.task, config=unit.config.name, key=unit.key, seed=unit.seed, round=unit.round)
    return out


def run_units(units: list[Unit], sim_settings, models: Models, eval_settings: EvalSettings,
              workers: int = 1, executor: ExecutorSettings | None = None) -> Iterator[dict]:
    """Yield each unit's result, in the order of ``units``, from ``workers`` workers (0: all cores) of the local
    pool or of Ray (``executor``)."""
    yield from run_ordered(_run, units, workers, _init_worker, (sim_settings, models.absolute(), eval_settings),
                           executor, teardown=_close_worker)


def _close_worker() -> None:
    _CTX.pop("ctx").sim.close()


def task_units(task: str, configs: list[Config], es: EvalSettings,
               layouts: list[tuple[str, int]] | None = None) -> list[Unit]:
    """Every unit of a task, with picture traces for ``es.pictures`` units of each configuration, spread over the
    object counts (or cases); the layouts task's units are ``layouts``, (kind, seed) pairs."""
    if (task == "layouts") != (layouts is not None):
        raise ValueError("the layouts task, and only it, takes a list of (kind, seed) layouts")
    units = []
    for config in configs:
        if task == "layouts":
            keys = [(kind, 0, seed) for kind, seed in layouts]
        elif task == "constrained":
            keys = [(c, 0, i) for c in es.constrained_cases for i in range(es.constrained_iterations)]
        else:
            keys = [(n, s, r) for n in es.object_counts for s in range(es.seeds) for r in range(es.rounds(n))]
        step = max(1, len(keys) // max(es.pictures, 1))
        for j, (key, seed, rnd) in enumerate(keys):
            trace = j % step == 0 and j // step < es.pictures
            units.append(Unit(task, config, key, seed, rnd, trace=trace))
    return units
