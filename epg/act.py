"""Run the trained EPG policy on one scene of your own: a top-down depth image and a target.

    python -m epg.act --depth scene.npy --pixel-size-m 0.002 --labels labels.png --target 3
    python -m epg.act --depth scene.png --pixel-size-m 0.002 --segment --target-pixel 120 215 --picture action.png

Input:
- ``--depth``: a top-down depth image, ``.npy`` in metres or a 16-bit ``.png`` in millimetres (0 = no reading),
  seen straight down on the table (``--height`` if the array already holds heights above the table, metres);
- ``--pixel-size-m``: its pixel size on the table plane; the image is resampled to the nets' pixel size (the
  simulator's, ``sim.workspace_m / sim.image_size``) and a window of the nets' size centred on the target is taken;
- masks: ``--labels`` (an integer image of the same shape, ``.png`` or ``.npy``: 0 = table, k = object k), or
  ``--segment`` (the depth-only segmenter of ``epg.sim.masks``, run at the nets' pixel size); the target:
  ``--target`` (its id in the labels) or ``--target-pixel ROW COL`` (a pixel of your image on it);
  ``--save-labels`` writes the label image used.
- settings: ``--params`` (default ``params.yaml``: run from the repository root) gives ``push.max`` and the nets'
  pixel size; the nets are ``data/models/*.pt`` unless ``--graspnet`` etc. say otherwise. The rule grasps at the
  CriticNet score ``train_push`` calibrated to ``push.tau``'s chance of success (kept in the fine-tuned CriticNet's
  checkpoint), or at ``push.tau`` itself for a CriticNet checkpoint without one.

Output: the chosen action as JSON on stdout (action "grasp" or "push"; the pixel (row, col) in your image; x, y in
metres from your image's centre, x to the right and y up; theta in radians counter-clockwise from +x: the jaws'
closing axis for a grasp, the direction of motion for a push; CriticNet's score of the best grasp), and with
``--picture`` a drawing of it. ``--pushes-done`` says how many pushes this target has had (the rule grasps once it
reaches ``push.max``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

DEFAULT_MODELS = {"graspnet": "data/models/graspnet.pt", "criticnet": "data/models/criticnet_finetuned.pt",
                  "pushnet": "data/models/pushnet.pt"}


class InputError(ValueError):
    """A user's input that cannot be used; the message says which file or option and why."""


def read_depth(path: str | Path, is_height: bool = False) -> np.ndarray:
    """(H, W) float32 metres from a .npy (metres) or a 16-bit .png (millimetres); NaN where there is no reading."""
    import cv2

    path = Path(path)
    if not path.exists():
        raise InputError(f"--depth {path}: no such file")
    if path.suffix.lower() == ".npy":
        d = np.load(path).astype(np.float64)
        if d.ndim == 3 and d.shape[-1] == 1:
            d = d[..., 0]
        if d.ndim != 2:
            raise InputError(f"--depth {path}: expected a 2-D image (H, W), got shape {d.shape}")
        finite = d[np.isfinite(d)]
        if not len(finite):
            raise InputError(f"--depth {path}: no finite values")
        if np.median(np.abs(finite)) > 20:
            raise InputError(f"--depth {path}: median {np.median(finite):.1f}: this looks like millimetres; a .npy "
                             f"depth image must be in metres (divide by 1000)")
        if not is_height:
            d[d <= 0] = np.nan  # a depth camera's "no reading" (0), as in a PNG
    elif path.suffix.lower() == ".png":
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise InputError(f"--depth {path}: not a readable PNG")
        if raw.dtype != np.uint16 or raw.ndim != 2:
            raise InputError(f"--depth {path}: a depth PNG must be single-channel 16-bit in millimetres; got "
                             f"{raw.dtype} with shape {raw.shape}")
        d = raw.astype(np.float64) / 1000.0
        d[raw == 0] = np.nan
    else:
        raise InputError(f"--depth {path}: use a .npy (metres) or a 16-bit .png (millimetres)")
    if is_height and np.nanmin(d) < -0.01:
        raise InputError(f"--depth {path}: --height given but the image has values down to {np.nanmin(d):.3f} m")
    if is_height and np.nanmedian(d) > 0.15:
        raise InputError(f"--depth {path}: --height given but the median is {np.nanmedian(d):.2f} m: this looks like "
                         f"depth (distance from the camera), not height above the table; drop --height")
    if np.isnan(d).all():
        raise InputError(f"--depth {path}: no valid readings")
    return d.astype(np.float32)


def read_labels(path: str | Path, shape: tuple[int, int]) -> np.ndarray:
    import cv2

    path = Path(path)
    if not path.exists():
        raise InputError(f"--labels {path}: no such file")
    lab = np.load(path) if path.suffix.lower() == ".npy" else cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if lab is None:
        raise InputError(f"--labels {path}: not a readable image")
    if lab.ndim != 2:
        raise InputError(f"--labels {path}: expected a 2-D integer image, got shape {lab.shape}")
    if lab.shape != shape:
        raise InputError(f"--labels {path}: shape {lab.shape} differs from the depth image's {shape}")
    if not np.issubdtype(lab.dtype, np.integer):
        raise InputError(f"--labels {path}: expected integer ids, got {lab.dtype}")
    if lab.max() > 255 or lab.min() < 0:
        raise InputError(f"--labels {path}: ids must be in 0..255 (got {lab.min()}..{lab.max()})")
    return lab.astype(np.uint8)


def to_height(depth: np.ndarray, table_depth_m: float | None) -> tuple[np.ndarray, float]:
    """Height above the table (metres) from depth; the table is at ``table_depth_m`` (default: the 95th
    percentile of the readings: the table is the farthest large surface). Missing readings become table."""
    table = float(np.nanpercentile(depth, 95)) if table_depth_m is None else float(table_depth_m)
    h = np.nan_to_num(table - depth, nan=0.0)
    return np.clip(h, 0.0, None).astype(np.float32), table


class Window:
    """The map between the user's image and the nets' ``size x size`` window: the image is resampled by ``f``
    (to the nets' pixel size), then a window centred on ``centre_rc`` (a pixel of the resampled image) is cut out,
    padded with table where the image is smaller, clamped inside it where it is larger."""

    def __init__(self, shape: tuple[int, int], f: float, size: int, centre_rc: tuple[float, float]):
        self.f, self.size = f, size
        self.rs, self.cs = max(1, round(shape[0] * f)), max(1, round(shape[1] * f))
        r0 = int(round(centre_rc[0] - size / 2))
        c0 = int(round(centre_rc[1] - size / 2))
        self.r0 = min(max(r0, min(0, self.rs - size)), max(0, self.rs - size)) if self.rs > size else \
            -((size - self.rs) // 2)
        self.c0 = min(max(c0, min(0, self.cs - size)), max(0, self.cs - size)) if self.cs > size else \
            -((size - self.cs) // 2)

    @staticmethod
    def resample(img: np.ndarray, f: float, nearest: bool) -> np.ndarray:
        import cv2

        rs, cs = max(1, round(img.shape[0] * f)), max(1, round(img.shape[1] * f))
        return cv2.resize(img, (cs, rs), interpolation=cv2.INTER_NEAREST_EXACT if nearest else cv2.INTER_AREA)

    def crop(self, res: np.ndarray) -> np.ndarray:
        """The window of a resampled image (``resample``)."""
        out = np.zeros((self.size, self.size), res.dtype)
        sr0, sc0 = max(self.r0, 0), max(self.c0, 0)
        sr1, sc1 = min(self.r0 + self.size, self.rs), min(self.c0 + self.size, self.cs)
        out[sr0 - self.r0:sr1 - self.r0, sc0 - self.c0:sc1 - self.c0] = res[sr0:sr1, sc0:sc1]
        return out

    def to_user(self, row: float, col: float) -> tuple[float, float]:
        """A window pixel's centre in the user's image (fractional row, col of the pixel grid)."""
        return (row + self.r0 + 0.5) / self.f - 0.5, (col + self.c0 + 0.5) / self.f - 0.5


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m epg.act", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--depth", required=True, help=".npy in metres or 16-bit .png in millimetres; 0 = no reading")
    ap.add_argument("--pixel-size-m", type=float, required=True, help="pixel size on the table plane, metres")
    target = ap.add_mutually_exclusive_group(required=True)
    target.add_argument("--target", type=int, help="the target's id in the label image")
    target.add_argument("--target-pixel", type=int, nargs=2, metavar=("ROW", "COL"),
                        help="a pixel of your image on the target (its mask is the target)")
    masks = ap.add_mutually_exclusive_group(required=True)
    masks.add_argument("--labels", help="label image (.png/.npy), 0 = table")
    masks.add_argument("--segment", action="store_true", help="segment with the depth-only segmenter")
    ap.add_argument("--height", action="store_true", help="--depth already holds heights above the table, metres")
    ap.add_argument("--table-depth-m", type=float, default=None, help="depth of the table (default: estimated)")
    ap.add_argument("--pushes-done", type=int, default=0, help="pushes this target has had (the rule grasps at "
                    "push.max)")
    ap.add_argument("--params", default="params.yaml", help="settings (push.tau, push.max, sim sizes)")
    for name, default in DEFAULT_MODELS.items():
        ap.add_argument(f"--{name}", default=default)
    ap.add_argument("--picture", default=None, help="write a PNG of the chosen action here")
    ap.add_argument("--save-labels", default=None, help="write the label image used (nets' pixel size) as a PNG")
    args = ap.parse_args(argv)
    try:
        out = act(args)
    except InputError as e:
        print(f"epg.act: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(out, indent=1))
    return 0


def act(args) -> dict:
    import torch

    from epg.action_space import ActionSpace
    from epg.models.checkpoint import critic_crop_px, export_for_inference, load_checkpoint
    from epg.policy.decision import PushGraspPolicy
    from epg.policy.grasp_module import EPGGraspModule
    from epg.sim.camera import Observation
    from epg.sim.config import SimSettings
    from epg.sim.masks import DepthEdgeMasks
    from epg.train.push_settings import PushSettings
    from pipeline.params import load_params, section

    if args.pixel_size_m <= 0 or args.pixel_size_m > 0.05:
        raise InputError(f"--pixel-size-m {args.pixel_size_m}: expected metres per pixel, e.g. 0.002")
    if not Path(args.params).exists():
        raise InputError(f"--params {args.params}: no such file; pass the params.yaml of the run that trained the "
                         f"nets (or run from the repository root)")
    params = load_params(args.params)
    sim_s, ps = section(params, "sim", SimSettings), section(params, "push", PushSettings)
    for name in DEFAULT_MODELS:
        if not Path(getattr(args, name)).exists():
            raise InputError(f"--{name} {getattr(args, name)}: no checkpoint; train with `dvc repro` first")
    try:
        crop = critic_crop_px(args.criticnet)  # the crop CriticNet was trained on
    except ValueError as e:
        raise InputError(f"--criticnet {args.criticnet}: {e}") from e
    # the CriticNet score the rule grasps at: the one train_push calibrated to push.tau's chance of success (kept in
    # the fine-tuned CriticNet's checkpoint), push.tau itself for a CriticNet without one
    calibrated = torch.load(args.criticnet, map_location="cpu", weights_only=True).get("threshold")
    tau = float(calibrated) if isinstance(calibrated, (int, float)) else ps.tau
    torch.set_num_threads(2)
    nets = {name: export_for_inference(load_checkpoint(getattr(args, name))[0]) for name in DEFAULT_MODELS}
    size = load_checkpoint(args.graspnet)[1].image_size
    if size != sim_s.image_size:
        raise InputError(f"--graspnet {args.graspnet} was trained on {size} px images but {args.params} has "
                         f"sim.image_size {sim_s.image_size}: pass the params.yaml of the run that trained the nets")
    net_px = sim_s.workspace_m / sim_s.image_size

    depth = read_depth(args.depth, args.height)
    height = np.nan_to_num(depth, nan=0.0).clip(0) if args.height else to_height(depth, args.table_depth_m)[0]
    f = args.pixel_size_m / net_px
    h_res = Window.resample(height, f, nearest=False)
    if args.segment:  # at the nets' pixel size, as in evaluation (the segmenter's thresholds are per pixel)
        lab_res = DepthEdgeMasks().labels(Observation(h_res, np.zeros(h_res.shape, np.uint8)))
    else:
        lab_res = Window.resample(read_labels(args.labels, height.shape), f, nearest=True)
    if args.save_labels:
        import cv2

        cv2.imwrite(str(args.save_labels), lab_res)
    if args.target_pixel is not None:
        r, c = args.target_pixel
        if not (0 <= r < height.shape[0] and 0 <= c < height.shape[1]):
            raise InputError(f"--target-pixel {r} {c}: outside the {height.shape} image")
        target = int(lab_res[min(int((r + 0.5) * f), lab_res.shape[0] - 1), min(int((c + 0.5) * f),
                                                                              lab_res.shape[1] - 1)])
        if not target:
            raise InputError(f"--target-pixel {r} {c}: on the table, not on an object's mask")
    else:
        target = args.target
        if target <= 0:
            raise InputError(f"--target {target}: 0 is the table; give an object's id (or --target-pixel)")
        if not (lab_res == target).any():
            ids = [int(i) for i in np.unique(lab_res) if i]
            raise InputError(f"--target {target}: not in the label image (ids present: {ids}; "
                             f"--save-labels writes the image, --target-pixel picks a mask by a pixel)")
    rows, cols = np.nonzero(lab_res == target)
    win = Window(height.shape, f, size, (rows.mean(), cols.mean()))
    h_net, lab_net = win.crop(h_res), win.crop(lab_res)
    if not (lab_net == target).any():
        raise InputError(f"target {target}: its mask vanished when resampled to {net_px * 1000:.2f} mm pixels")
    space = ActionSpace(image_size=size, workspace_m=size * net_px)
    grasp = EPGGraspModule(nets["graspnet"], nets["criticnet"], space, crop)
    policy = PushGraspPolicy(grasp, nets["pushnet"] if ps.max > 0 else None, space, sim_s.push_distance_m, tau,
                             ps.max, ps.reach_m)
    d = policy.decide(h_net, lab_net, target, args.pushes_done)
    out = d.as_dict()
    if d.kind in ("grasp", "push"):
        _, r, c = out.pop("index")
        ur, uc = win.to_user(r, c)
        H, W = height.shape
        out.update(pixel={"row": ur, "col": uc}, x=((uc + 0.5) - W / 2) * args.pixel_size_m,
                   y=(H / 2 - (ur + 0.5)) * args.pixel_size_m, theta_deg=float(np.degrees(out["theta"])))
    out["target"] = target
    out["masks"] = int(len(np.unique(lab_net[lab_net > 0])))  # masks in the nets' window (a merge shows here)
    out["settings"] = {"tau": tau, "push_tau": ps.tau, "max_pushes": ps.max, "pushes_done": args.pushes_done,
                       "net_pixel_size_m": net_px, "resampled_by": win.f}
    if args.picture:
        from epg.report.draw import BLUE, draw_push, save_png
        from epg.report.episodes import episode_picture

        img = episode_picture(space, h_net, lab_net, target, [], sim_s.push_distance_m,
                              d.grasp if d.kind == "grasp" else None, d.score >= tau,
                              title=f"{d.kind} ({d.reason}), score {d.score:.2f}")
        if d.kind == "push":
            draw_push(img, space, d.push.x, d.push.y, d.push.theta, sim_s.push_distance_m, BLUE, 4)
        save_png(args.picture, img)
        out["picture"] = str(args.picture)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
