"""Pictures of push episodes, like the paper's Fig. 1: the height map with the target highlighted, numbered push
arrows, and the final imagined grasp as a rectangle with the fingers (green: it succeeds, red: it fails)."""

from __future__ import annotations

import cv2
import numpy as np

from epg.action_space import ActionSpace
from epg.report.draw import BLUE, GREEN, RED, draw_grasp, draw_push, render_scene

TARGET_RED = np.array([230, 40, 40], np.float32)


def episode_picture(space: ActionSpace, height_m: np.ndarray, labels: np.ndarray, target: int,
                    pushes: list[tuple[float, float, float]], push_distance_m: float, grasp=None,
                    grasp_success: bool = False, scale: int = 4, title: str = "") -> np.ndarray:
    """RGB image of the scene before the episode, with its pushes (1, 2, ...) and the final grasp."""
    img = render_scene(height_m, None, scale).astype(np.float32)
    if target > 0:  # 0: the target has no mask (pushed out of view or hidden)
        m = cv2.resize((labels == target).astype(np.uint8), None, fx=scale, fy=scale,
                       interpolation=cv2.INTER_NEAREST).astype(bool)
        img[m] = 0.45 * img[m] + 0.55 * TARGET_RED
    img = img.astype(np.uint8)
    for i, (x, y, th) in enumerate(pushes, 1):
        draw_push(img, space, x, y, th, push_distance_m, BLUE, scale)
        u = int(((x - space.center_xy[0]) / space.pixel_size_m + space.image_size / 2) * scale)
        v = int((space.image_size / 2 - (y - space.center_xy[1]) / space.pixel_size_m) * scale)
        cv2.putText(img, str(i), (u + 3, v - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    if grasp is not None:
        draw_grasp(img, space, grasp.x, grasp.y, grasp.theta, GREEN if grasp_success else RED, scale, thickness=2)
    if title:
        cv2.putText(img, title, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def before_after(space: ActionSpace, start: tuple, pushes: list[tuple[float, float, float]], end: tuple, grasp,
                 success: bool, push_distance_m: float, before_title: str, after_title: str) -> np.ndarray:
    """Before (the target highlighted, the numbered pushes) and after (the grasp rectangle with its fingers, green
    when it succeeds), side by side. ``start``/``end``: (height, labels, target id); ``grasp``: anything with
    ``x``, ``y``, ``theta``, or None."""
    height, labels, target = start
    before = episode_picture(space, height, labels, target, pushes, push_distance_m, title=before_title)
    height_after, labels_after, target_after = end
    after = episode_picture(space, height_after, labels_after, target_after, [], push_distance_m, grasp, success,
                            title=after_title)
    return np.concatenate([before, np.full((before.shape[0], 6, 3), 255, np.uint8), after], axis=1)


def episode_pair(space: ActionSpace, start: tuple, pushes: list[tuple[float, float, float]], end: tuple,
                 grasp: tuple[float, float, float] | None, success: bool, push_distance_m: float,
                 title: str) -> np.ndarray:
    """An evaluation episode (``before_after``): ``grasp`` is the tried grasp's (x, y, theta), None when the target
    was lost; ``success``: it lifted the target."""
    from types import SimpleNamespace

    g = SimpleNamespace(x=grasp[0], y=grasp[1], theta=grasp[2]) if grasp is not None else None
    outcome = "target lost" if grasp is None else "grasp " + ("succeeds" if success else "fails")
    return before_after(space, start, pushes, end, g, success, push_distance_m,
                        f"{title}: {len(pushes)} push{'es' if len(pushes) != 1 else ''}", outcome)


def bandit_episode_pair(space: ActionSpace, ep, push_distance_m: float, title: str) -> np.ndarray:
    """A bandit episode (``epg.policy.episodes.Episode``, ``before_after``): the rewards of its pushes, and the final
    imagined grasp."""
    choices = [(c.x, c.y, c.theta) for c, *_ in ep.history]
    rewards = ", ".join(f"{r:.2f}" for _, r, *_ in ep.history)
    _, _, after, height_after = ep.history[-1]
    outcome = "target out of view" if not ep.target else \
        "imagined grasp " + ("succeeds" if after.success else "fails")
    return before_after(space, ep.start, choices, (height_after, ep.labels, ep.target), after.choice, after.success,
                        push_distance_m, f"{title}: rewards {rewards}", f"after: {outcome}")
