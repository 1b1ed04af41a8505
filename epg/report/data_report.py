"""Data report of a grasp store: positive rate by object count and by object, and pictures of sampled grasps."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from epg.action_space import ActionSpace
from epg.data.store import GraspStore
from epg.report.draw import GREEN, RED, draw_grasp, render_scene, save_png


def positive_rates(store: GraspStore) -> dict:
    label = store.load("grasp/label").astype(bool)
    obs = store.load("grasp/obs")
    target = store.load("grasp/target").astype(int)
    n_objects = store.load("obs/n_objects")[obs]
    objects = store.load("obs/objects")
    lib = objects[obs, target - 1]
    by_count = {int(n): {"grasps": int((n_objects == n).sum()), "positive_rate": float(label[n_objects == n].mean())}
                for n in np.unique(n_objects)}
    by_object = {}
    for i in np.unique(lib):
        m = lib == i
        by_object[store.object_names[i] if i >= 0 else "?"] = {"grasps": int(m.sum()),
                                                                "positive_rate": float(label[m].mean())}
    return {"grasps": int(len(label)), "observations": int(store.n_obs), "positive_rate": float(label.mean()),
            "by_object_count": by_count, "by_object": by_object}


def write_data_report(store: GraspStore, out_dir: str | Path, settings: dict, n_pictures: int = 4,
                      grasps_per_picture: int = 24) -> dict:
    """``README.md`` and ``positive_rates.json`` in out_dir, pictures in out_dir/pictures (rewritten whole)."""
    out = Path(out_dir)
    pics = out / "pictures"
    if pics.exists():
        shutil.rmtree(pics)
    pics.mkdir(parents=True)
    rates = positive_rates(store)
    (out / "positive_rates.json").write_text(json.dumps(rates, indent=1))
    space = ActionSpace(image_size=store.image_size, workspace_m=store.image_size * store.root.attrs["pixel_size_m"])
    obs_of = store.load("grasp/obs")
    pose, label = store.load("grasp/pose"), store.load("grasp/label")
    rng = np.random.default_rng(0)
    pictures = []
    for i in np.linspace(0, store.n_obs - 1, min(n_pictures, store.n_obs)).astype(int):
        scene = render_scene(store["obs/height"][i], store["obs/label"][i])
        img = scene.copy()
        idx = np.nonzero(obs_of == i)[0]
        for j in rng.choice(idx, size=min(grasps_per_picture, len(idx)), replace=False):
            draw_grasp(img, space, *pose[j], GREEN if label[j] else RED, filled_fingers=False)
        name = f"pictures/grasps_obs{i:05d}.png"
        save_png(out / name, np.concatenate([scene, np.full((scene.shape[0], 8, 3), 255, np.uint8), img], axis=1))
        pictures.append(name)
    counts = sorted(rates["by_object_count"].items())
    lines = ["# Grasp data report", "", "Produced by `dvc repro collect` with these settings:", "", "```json",
             json.dumps(settings, indent=1), "```", "",
             f"{rates['grasps']} labelled grasps on {rates['observations']} observations; positive rate "
             f"{rates['positive_rate']:.3f}.", "",
             "| objects in the observation | grasps | positive rate |", "|---|---|---|"]
    lines += [f"| {n} | {v['grasps']} | {v['positive_rate']:.3f} |" for n, v in counts]
    objs = sorted(rates["by_object"].items(), key=lambda kv: -kv[1]["grasps"])
    lines += ["", "Positive rate by object (the 15 most sampled; all in positive_rates.json):", "",
              "| object | grasps | positive rate |", "|---|---|---|"]
    lines += [f"| {k} | {v['grasps']} | {v['positive_rate']:.3f} |" for k, v in objs[:15]]
    lines += ["", "Height maps with masks, and a random subset of the sampled grasps (green: success, red: "
              "failure; jaw gap and finger outlines):", ""] + [f"![]({p})" for p in pictures]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return rates
