"""Step 2's loop: epsilon-greedy pushes in the bandit environment, a PushNet update and a CriticNet fine-tuning
step after each (paper Sec. III-C, step 2)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from tqdm import tqdm

from epg.policy.episodes import Episode, PushEpisodes
from epg.policy.pushing import choose_push, push_q_maps
from epg.train.push_learner import CriticFineTuner, PushLearner
from epg.train.push_settings import PushSettings

MAX_SKIPPED = 200  # targets without any candidate push, beyond one per step taken, before giving up


def train_push(env: PushEpisodes, learner: PushLearner, critic: CriticFineTuner, settings: PushSettings,
               push_distance_m: float, rng: np.random.Generator,
               on_episode: Callable[[Episode], None] | None = None,
               on_step: Callable[[dict], None] | None = None) -> list[dict]:
    """Run ``settings.steps`` pushes; returns one row per step (reward, epsilon, losses, scores, success, and where
    its wall time went: ``search_s`` finding the episode's target (new scenes, observations and imagined grasps of
    targets a grasp already lifts), ``choose_s`` PushNet's maps for the choice, ``push_s`` the push with its imagined
    grasp, ``learn_s`` PushNet's update and CriticNet's fine-tuning step; the loop's own work, logging included, is
    counted in the next step's ``search_s``, so the four add up to ``wall_s``)."""
    space = env.sim.space
    history: list[dict] = []
    ep: Episode | None = None
    bar = tqdm(total=settings.steps, desc="train_push", unit="step", dynamic_ncols=True)
    skipped = 0
    mark = t0 = time.perf_counter()  # the end of the last step: what follows until a choice is the search
    while len(history) < settings.steps:
        if ep is None or ep.done:
            if ep is not None and on_episode is not None:
                on_episode(ep)
            ep = env.next_episode()
            if ep.done:  # push.max = 0: nothing to learn
                raise ValueError("push.max = 0 means never push: there is nothing for train_push to learn")
        step = len(history)
        eps = settings.epsilon(step)
        t_choose = time.perf_counter()
        # as in the evaluation's rule, a push that moved nothing is not chosen again on the same scene (greedy
        # steps would otherwise repeat it, each one a wasted sample of the same pixel)
        cands = ep.candidates(space, push_distance_m, settings.reach_m)
        # PushNet's maps only for a greedy choice (exploration draws the same way without them)
        choice = choose_push(lambda e=ep: push_q_maps(learner.net, e.obs.height_m, e.labels, e.target), cands, space,
                             eps, rng)
        if choice is None:
            ep.done, skipped = True, skipped + 1  # no candidate left: none touches anything, or all moved nothing
            if skipped > MAX_SKIPPED + len(history):
                raise RuntimeError(f"train_push: {skipped} targets in a row had no candidate push "
                                   f"(push.reach_m={settings.reach_m} too small?)")
            continue
        before = ep.before
        t_push = time.perf_counter()
        t = env.push(ep, choice)
        t_learn = time.perf_counter()
        learner.add(t)
        loss = learner.update()
        for item in env.imagined:
            critic.add(*item)
        env.imagined.clear()
        critic_mse = critic.update()
        t_end = time.perf_counter()
        row = {"step": step + 1, "reward": t.reward, "epsilon": eps, "push_loss": loss,
               "critic_mse": float("nan") if critic_mse is None else critic_mse, "score_before": before.score,
               "score_after": ep.before.score, "success_after": float(ep.before.success),
               "explored": float(np.isnan(choice.q)), "episode_done": float(ep.done),
               "wall_s": t_end - t0, "search_s": t_choose - mark, "choose_s": t_push - t_choose,
               "push_s": t_learn - t_push, "learn_s": t_end - t_learn}
        history.append(row)
        if on_step is not None:
            on_step(row)
        bar.set_postfix(reward=f"{np.mean([h['reward'] for h in history[-50:]]):.3f}", eps=f"{eps:.2f}",
                        steps_per_s=f"{len(history) / max(time.perf_counter() - t0, 1e-6):.2f}")
        bar.update(1)
        mark = t_end
    bar.close()
    if ep is not None and on_episode is not None and ep.history:
        on_episode(ep)
    if history:
        history[-1]["skipped_episodes"] = skipped
    return history
