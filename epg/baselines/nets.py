"""A baseline's pair of Q-networks (grasp, push), how they read the goal, and their checkpoint."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from epg.action_space import ActionSpace
from epg.baselines.network import GoalQNet, QNetSettings

CHECKPOINT_FORMAT = "epg.baselines/1"


class BaselineNets:
    """A baseline's grasp and push Q-networks and how they read the goal.

    ``goal_input``: the goal mask is an input channel (Xu et al. 2021, and Wang et al. 2022's "mask" variant,
    ``baselines.wang_goal_input``); False is a goal-agnostic net (Wang as its public code, the default), whose maps
    do not depend on it.
    """

    def __init__(self, method: str, goal_input: bool, settings: QNetSettings | None = None,
                 precision: str = "fp32"):
        self.method, self.goal_input, self.precision = method, goal_input, precision
        self.settings = settings or QNetSettings()
        self.grasp, self.push = GoalQNet(self.settings, precision), GoalQNet(self.settings, precision)

    def goal_channel(self, mask: np.ndarray) -> np.ndarray:
        return mask if self.goal_input else np.zeros_like(mask)

    @torch.no_grad()
    def grasp_maps(self, height: np.ndarray, goal: np.ndarray, space: ActionSpace) -> np.ndarray:
        """(n_grasp, H, W) grasp Q maps of one observation (``goal``: the goal's bool mask)."""
        angles = torch.arange(space.n_grasp, dtype=torch.float32) * space.grasp_step_rad
        return _maps(self.grasp, height, self.goal_channel(goal), angles)

    @torch.no_grad()
    def push_maps(self, height: np.ndarray, goal: np.ndarray, space: ActionSpace) -> np.ndarray:
        angles = torch.arange(space.n_push, dtype=torch.float32) * space.push_step_rad
        return _maps(self.push, height, self.goal_channel(goal), angles)

    def eval(self) -> BaselineNets:
        self.grasp.eval(), self.push.eval()
        return self

    def save(self, path: str | Path, extra: dict | None = None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        torch.save({"format": CHECKPOINT_FORMAT, "method": self.method, "goal_input": self.goal_input,
                    "settings": asdict(self.settings), "precision": self.precision, "grasp": self.grasp.state_dict(),
                    "push": self.push.state_dict(), **(extra or {})}, tmp)
        tmp.replace(path)  # a killed run never leaves half a checkpoint
        return path

    @classmethod
    def load(cls, path: str | Path) -> BaselineNets:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no baseline checkpoint; run `dvc repro train_baseline_<method>` "
                                    f"(xu2021 or wang2022) first")
        ck = torch.load(path, map_location="cpu", weights_only=False)
        if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{path}: not a baseline checkpoint (format {CHECKPOINT_FORMAT!r}); EPG's nets load "
                             f"with epg.models.checkpoint.load_checkpoint")
        s = ck["settings"]
        nets = cls(ck["method"], ck["goal_input"], QNetSettings(**{**s, "layers_per_block":
                                                                   tuple(s["layers_per_block"])}),
                   ck.get("precision", "fp32"))  # the precision it was trained in (before it was kept: fp32)
        nets.grasp.load_state_dict(ck["grasp"])
        nets.push.load_state_dict(ck["push"])
        # a loaded checkpoint is for inference: channels-last weights make the 18-orientation forward 1.09x (one
        # thread, as evaluation workers run) to 1.22x (two threads) faster on an idle 2-core CPU (python -m
        # epg.bench.nets --baselines); the maps agree to ~1e-7
        for net in (nets.grasp, nets.push):
            net.to(memory_format=torch.channels_last)
        return nets.eval()


def _maps(net: GoalQNet, height: np.ndarray, goal: np.ndarray, angles: torch.Tensor) -> np.ndarray:
    h = torch.from_numpy(np.ascontiguousarray(height, dtype=np.float32))
    g = torch.from_numpy(np.ascontiguousarray(goal, dtype=np.float32))
    return net.q_maps(h, g, angles).numpy()
