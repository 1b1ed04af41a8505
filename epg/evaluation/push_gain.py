"""Does a pusher free targets? Imagined grasp success after up to ``max_pushes`` pushes, on held-out scenes of
test objects, for targets whose first imagined grasp fails; every pusher on the same targets from the same state.

Pushers: ``none`` (0 by construction on these targets: it is the reference the others must beat), ``random``
(a uniformly random candidate push, seeded per target) and ``pushnet`` (PushNet's best candidate); as in the
evaluation, a push that moved nothing is not chosen again on the same scene. Counts come with Wilson 95 %
intervals.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from tqdm import tqdm

from epg.evaluation.stats import paired_counts, wilson
from epg.policy.episodes import Episode, PushEpisodes
from epg.policy.pushing import choose_push, push_q_maps

PUSH_GAIN_SCENES_SEED = 515151  # train_push's push-gain check: held-out scenes, never the training scenes (those draw
# seeds from the stage's generator), never the evaluation tables' (epg.evaluation.tasks.TABLE_SCENES_SEED)


def random_pusher(space, push_distance_m: float, reach_m: float) -> Callable:
    """A uniformly random candidate push (never one that moved nothing on this scene: ``Episode.futile``)."""
    def choose(ep: Episode, pushnet_unused, rng):
        return choose_push(None, ep.candidates(space, push_distance_m, reach_m), space, 1.0, rng)
    return choose


def pushnet_pusher(space, push_distance_m: float, reach_m: float) -> Callable:
    """PushNet's best candidate push (never one that moved nothing on this scene: ``Episode.futile``)."""
    def choose(ep: Episode, pushnet, rng):
        cands = ep.candidates(space, push_distance_m, reach_m)
        q = push_q_maps(pushnet, ep.obs.height_m, ep.labels, ep.target)
        return choose_push(q, cands, space, 0.0, rng)
    return choose


def scene_targets(env: PushEpisodes, pushnet, pushers: dict[str, Callable], scene: int, n_objects: int,
                  seed: int = PUSH_GAIN_SCENES_SEED, picture: Callable | None = None,
                  n_pictures: int = 0) -> list[dict]:
    """Every push-gain target of one held-out scene: ``{"record": ..., "mismatches": k, "pictures": [...]}`` in
    object order. A target depends only on (seed, scene, object), never on the targets before it."""
    scene_seed = seed + scene
    env.new_scene(n_objects, seed=scene_seed)
    out, drawn = [], {name: 0 for name in pushers}
    for k, obj in enumerate(sorted(env.sim.objects)):
        # every target, and every pusher on it, starts from a freshly dropped copy of the scene (same seed, same
        # scene): a restored state was measured to differ after many pushes (Bullet's broadphase is not part of a
        # saved state). A drop resets the whole simulation, so the first target starts from the drop that listed
        # the objects, and the first pusher from the drop on which its target was found (as if dropped again)
        if k:
            env.new_scene(n_objects, seed=scene_seed)
        first = env.episode_for(obj)
        if first is None:
            continue  # hidden, or its first imagined grasp succeeds: not a push-gain target
        start = first.before  # ``first`` itself moves on with the first pusher's pushes
        record, mismatches, pictures = {"scene": scene, "object": obj, "before": start.score}, 0, []
        for i, (name, choose) in enumerate(pushers.items()):
            if i:
                env.new_scene(n_objects, seed=scene_seed)
            ep = env.episode_for(obj) if i else first
            if ep is None or ep.before != start:
                mismatches += 1  # counted and reported; the pusher still runs from its own start
                if ep is None:
                    record[name] = {"success": False, "pushes": []}
                    continue
            rng = np.random.default_rng([seed, scene, obj])
            # as the evaluation's rule does, a push that left this very scene as it was is not chosen again until
            # something moves (``Episode.futile``: a greedy PushNet would repeat it to the limit)
            while not ep.done:
                choice = choose(ep, pushnet, rng)
                if choice is None:
                    break
                env.push(ep, choice)
            record[name] = {"success": bool(ep.before.success), "pushes": [(c.x, c.y, c.theta) for c, *_ in
                                                                            ep.history]}
            if picture is not None and ep.history and drawn[name] < n_pictures:
                drawn[name] += 1
                pictures.append((name, picture(ep, f"{name}, scene {scene}, target {obj}")))
        env.imagined.clear()
        out.append({"record": record, "mismatches": mismatches, "pictures": pictures})
    return out


def summarize_targets(targets: list[dict], pushers: list[str], n_pictures: int) -> tuple[dict, list]:
    """The push-gain summary (see ``compare_pushers``) of the targets, in order, and their first pictures."""
    out = {name: {"successes": 0, "pushes": 0} for name in ["none", *pushers]}
    pictures = []
    for t in targets:
        for name in pushers:
            r = t["record"][name]
            out[name]["successes"] += int(r["success"])
            out[name]["pushes"] += len(r["pushes"])
        for name, img in t["pictures"]:
            if sum(p[0] == name for p in pictures) < n_pictures:
                pictures.append((name, img))
    n = len(targets)
    for v in out.values():
        v["rate"] = v["successes"] / max(n, 1)
        v["ci95"] = wilson(v["successes"], n)
    episodes = [t["record"] for t in targets]
    out["targets"], out["episodes"] = n, episodes
    out["start_mismatches"] = sum(t["mismatches"] for t in targets)
    if "pushnet" in pushers and "random" in pushers:
        out["paired"] = paired_counts(episodes, "pushnet", "random")
    return out, pictures


def first_targets(per_scene, n_targets: int) -> list[dict]:
    """The first ``n_targets`` targets of an iterable of scenes' target lists (stops reading once it has them)."""
    targets: list[dict] = []
    bar = tqdm(total=n_targets, desc="push gain", unit="target", dynamic_ncols=True)
    for scene in per_scene:
        take = scene[:n_targets - len(targets)]
        targets += take
        bar.update(len(take))
        if len(targets) >= n_targets:
            break
    bar.close()
    return targets


def compare_pushers(env: PushEpisodes, pushnet, pushers: dict[str, Callable], n_targets: int,
                    object_counts: tuple[int, ...], seed: int = PUSH_GAIN_SCENES_SEED, max_scenes: int = 200,
                    picture: Callable | None = None, n_pictures: int = 0) -> tuple[dict, list]:
    """({"targets": n, "<name>": {"successes", "rate", "ci95", "pushes"}, "paired": {...}, "episodes": [...]},
    pictures) over ``n_targets``; ``picture(ep, name)`` draws an episode (the first ``n_pictures`` of each pusher).

    ``env`` draws the scenes (scene i has ``object_counts[i % len]`` objects); each (target, pusher) starts from a
    fresh drop of its scene. An episode stops at the first imagined success (the training-time quantity: what
    ``push.max`` pushes can do for the imagined grasp, not the tau decision rule of the full policy). In this
    process; ``epg.evaluation.push_gain_tasks`` runs the same scenes as tasks on the pool or Ray.
    """
    per_scene = (scene_targets(env, pushnet, pushers, scene, object_counts[scene % len(object_counts)], seed,
                               picture, n_pictures) for scene in range(max_scenes))
    return summarize_targets(first_targets(per_scene, n_targets), list(pushers), n_pictures)
