"""Benchmark of the networks on CPU: parameters, forward and training-step time per image, one full decision.

``epg-bench-nets`` (or ``python -m epg.bench.nets``) prints, for GraspNet, CriticNet and PushNet, equivariant and
plain twin, at ``--image-size`` (default 128) with ``--threads`` torch threads (default 2):

* parameters and build time;
* forward time per image in eval mode (escnn, batch ``--batch``) and of the exported plain-torch net (batch 1);
* training-step time per image (forward + loss + backward + Adam step, batch ``--batch``);

and the time of one full decision of the policy on one observation: exported GraspNet and PushNet forward, the
best grasp on the target mask, ``draw_grasp`` and CriticNet on it (the paper's Fig. 2 loop without simulation).
Times are medians over ``--repeats`` runs; the machine's load average is printed with them. ``--baselines``
times the baselines' Q-net instead (all 18 orientations of one observation, contiguous against channels-last, and
``q_maps`` with its kept rotation grids against the plain forward that recomputes them). ``--loads`` times building
EPG's three nets for a checkpoint load, with escnn's initial weights drawn (as before ``load_checkpoint`` skipped
them) and without (as it does now).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F

from epg.action_space import ActionSpace
from epg.models import ModelSettings, build_model, draw_grasp, export_for_inference


def synthetic_observation(size: int, n_objects: int = 8, seed: int = 0):
    """Height map ``(1, 1, S, S)``, target mask ``(1, 1, S, S)``, label image ``(1, S, S)`` of random boxes."""
    rng = np.random.default_rng(seed)
    height = np.zeros((size, size), np.float32)
    labels = np.zeros((size, size), np.int64)
    for i in range(n_objects):
        r, c = rng.integers(size // 8, size - size // 4, 2)
        h, w = rng.integers(size // 16, size // 6, 2)
        height[r : r + h, c : c + w] = rng.uniform(0.02, 0.08)
        labels[r : r + h, c : c + w] = i + 1
    target = (labels == labels.max()).astype(np.float32)
    return (torch.from_numpy(height)[None, None], torch.from_numpy(target)[None, None], torch.from_numpy(labels)[None])


def median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (allocations, escnn filter expansion)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def interleaved_medians(a: Callable[[], object], b: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median seconds of ``a`` and of ``b``, timed alternately (a, b, a, b, ...) so that a change of the machine's
    load during the benchmark reaches both alike."""
    a(), b()
    ta, tb = [], []
    for _ in range(repeats):
        for fn, times in ((a, ta), (b, tb)):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    return statistics.median(ta), statistics.median(tb)


def net_inputs(kind: str, batch: int, size: int) -> tuple:
    height, target, labels = synthetic_observation(size)
    if kind == "graspnet":
        return (height.repeat(batch, 1, 1, 1),)
    if kind == "criticnet":
        grasp = torch.rand(batch, 1, size, size)
        return (torch.cat([height, target, (labels > 0).float()[:, None], grasp[:1]], 1).repeat(batch, 1, 1, 1),)
    return height.repeat(batch, 1, 1, 1), target.repeat(batch, 1, 1, 1), labels.repeat(batch, 1, 1)


def loss_of(kind: str, out: torch.Tensor) -> torch.Tensor:
    """Stand-ins of the paper's losses: BCE on every grasp pixel, MSE on the score, Huber on one push per image."""
    if kind == "graspnet":
        return F.binary_cross_entropy_with_logits(out, torch.zeros_like(out))
    if kind == "criticnet":
        return F.mse_loss(torch.sigmoid(out), torch.ones_like(out))
    q = out.flatten(1)[:, 0]
    return F.huber_loss(q, torch.ones_like(q))


def bench_net(kind: str, settings: ModelSettings, batch: int, repeats: int) -> dict:
    t0 = time.perf_counter()
    model = build_model(kind, settings)
    build_s = time.perf_counter() - t0
    size = settings.image_size
    row = {"net": type(model).__name__, "params": sum(p.numel() for p in model.parameters()), "build_s": build_s}

    optimiser = torch.optim.Adam(model.parameters(), lr=1e-4)
    train_inputs = net_inputs(kind, batch, size)

    def train_step() -> None:
        optimiser.zero_grad(set_to_none=True)
        loss_of(kind, model(*train_inputs)).backward()
        optimiser.step()

    model.train()
    row["train_step_s_per_image"] = median_time(train_step, max(1, repeats // 2)) / batch
    model.eval()
    with torch.no_grad():
        row["forward_s_per_image"] = median_time(lambda: model(*train_inputs), repeats) / batch
        exported, one = export_for_inference(model), net_inputs(kind, 1, size)
        row["exported_forward_s"] = median_time(lambda: exported(*one), repeats)
    return row


def full_decision(settings: ModelSettings, repeats: int) -> float:
    """Median seconds of GraspNet + PushNet on one observation and CriticNet on the best target grasp."""
    space = ActionSpace(image_size=settings.image_size, n_grasp=settings.n_grasp_orientations,
                        n_push=settings.n_push_orientations)
    grasp_net, push_net, critic = (export_for_inference(build_model(k, settings))
                                   for k in ("graspnet", "pushnet", "criticnet"))
    height, target, labels = synthetic_observation(settings.image_size)

    @torch.no_grad()
    def decide() -> tuple[float, int]:
        grasp_q = grasp_net(height)[0]
        push_q = push_net(height, target, labels)[0]
        masked = grasp_q.masked_fill(target[0] < 0.5, float("-inf"))
        k, row, col = np.unravel_index(int(masked.argmax()), masked.shape)
        x, y, theta = space.grasp_index_to_pose(k, row, col)
        grasp_image = torch.from_numpy(draw_grasp(space, x, y, theta))[None, None]
        critic_in = torch.cat([height, target, (labels > 0).float()[:, None], grasp_image], dim=1)
        score = torch.sigmoid(critic(critic_in))[0].item()
        return score, int(push_q.argmax())

    return median_time(decide, repeats)


def run_benchmark(settings: ModelSettings, batch: int = 4, repeats: int = 5) -> tuple[list[dict], dict[str, float]]:
    """Rows of ``bench_net`` for the three nets, equivariant then twin, and full-decision seconds of each kind."""
    rows, decisions = [], {}
    for equivariant in (True, False):
        s = ModelSettings.from_dict({**settings.to_dict(), "equivariant": equivariant})
        rows += [bench_net(kind, s, batch, repeats) for kind in ("graspnet", "criticnet", "pushnet")]
        decisions["equivariant" if equivariant else "twin"] = full_decision(s, repeats)
    return rows, decisions


def bench_baseline_qnet(image_size: int, n_orientations: int, repeats: int) -> dict[str, float]:
    """Median seconds of one baseline Q-net's ``q_maps`` (all orientations of one observation, the baselines'
    cost per decision and net) with contiguous and with channels-last weights, and the largest difference."""
    from epg.baselines.network import GoalQNet

    net = GoalQNet().eval()
    height, target, _ = synthetic_observation(image_size)
    h, g = height[0, 0], target[0, 0]
    angles = torch.arange(n_orientations, dtype=torch.float32) * (np.pi / n_orientations)
    out = {}
    with torch.no_grad():
        ref = net.q_maps(h, g, angles)
        out["contiguous_s"] = median_time(lambda: net.q_maps(h, g, angles), repeats)
        net.to(memory_format=torch.channels_last)
        out["max_abs_diff"] = float((net.q_maps(h, g, angles) - ref).abs().max())
        x = net.inputs(h[None], g[None]).expand(len(angles), -1, -1, -1)
        # q_maps keeps its rotation grids; the plain forward recomputes them (as q_maps did before)
        out["channels_last_s"], out["grids_recomputed_s"] = interleaved_medians(
            lambda: net.q_maps(h, g, angles), lambda: net(x, angles), repeats)
        out["grids_equal"] = bool(torch.equal(net(x, angles), net.q_maps(h, g, angles)))
    return out


def bench_loads(settings: ModelSettings, repeats: int) -> dict[str, float]:
    """Median seconds to build EPG's three nets (GraspNet, CriticNet, PushNet) for a checkpoint load: with escnn's
    initial weights drawn, and inside ``weights_loaded_after`` as ``load_checkpoint`` builds them."""
    from epg.models.unet import weights_loaded_after

    def build_all():
        for kind in ("graspnet", "criticnet", "pushnet"):
            build_model(kind, settings)

    def build_uninitialised():
        with weights_loaded_after():
            build_all()

    build_all()  # escnn's bases are built and cached on first use: time what every later build pays
    return {"initialised_s": median_time(build_all, repeats), "uninitialised_s": median_time(build_uninitialised,
                                                                                              repeats)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baselines", action="store_true",
                        help="only the baselines' Q-net: 18 orientations of one observation, contiguous against "
                             "channels-last weights, kept rotation grids against recomputed ones")
    parser.add_argument("--loads", action="store_true",
                        help="only the time to build EPG's three nets for a checkpoint load, with and without "
                             "escnn's initial weights")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    if args.baselines:
        load_start = os.getloadavg()[0]
        b = bench_baseline_qnet(args.image_size, 18, args.repeats)
        print(f"baseline Q-net, 18 orientations at {args.image_size} px, torch threads {args.threads}, median of "
              f"{args.repeats} (1-min load average at start {load_start:.2f}): contiguous {b['contiguous_s']:.3f} s, "
              f"channels-last {b['channels_last_s']:.3f} s ({b['contiguous_s'] / b['channels_last_s']:.2f}x); "
              f"largest difference {b['max_abs_diff']:.1e}; channels-last with the rotation grids recomputed "
              f"{b['grids_recomputed_s']:.3f} s ({b['grids_recomputed_s'] / b['channels_last_s']:.2f}x the kept "
              f"grids', maps {'equal' if b['grids_equal'] else 'DIFFERENT'})")
        return
    if args.loads:
        load_start = os.getloadavg()[0]
        b = bench_loads(ModelSettings(image_size=args.image_size).validate(), args.repeats)
        print(f"building GraspNet + CriticNet + PushNet (C6, {args.image_size} px) for a load, median of "
              f"{args.repeats} (1-min load average at start {load_start:.2f}): with escnn's initial weights "
              f"{b['initialised_s']:.2f} s, without (load_checkpoint) {b['uninitialised_s']:.2f} s")
        return
    settings = ModelSettings(image_size=args.image_size).validate()
    load_start = os.getloadavg()[0]
    rows, decisions = run_benchmark(settings, args.batch, args.repeats)

    print(f"image {args.image_size}x{args.image_size}, torch threads {args.threads}, batch {args.batch}, "
          f"median of {args.repeats}; 1-min load average at start {load_start:.2f}, end {os.getloadavg()[0]:.2f}")
    print(f"{'net':<14}{'params':>10}{'build s':>9}{'fwd ms/img':>12}{'export ms':>11}{'train ms/img':>14}")
    for r in rows:
        print(f"{r['net']:<14}{r['params']:>10,}{r['build_s']:>9.2f}{1e3 * r['forward_s_per_image']:>12.1f}"
              f"{1e3 * r['exported_forward_s']:>11.1f}{1e3 * r['train_step_s_per_image']:>14.1f}")
    for name, seconds in decisions.items():
        print(f"full decision, {name} (exported GraspNet + PushNet + CriticNet on one observation): "
              f"{seconds:.3f} s (target < 0.3 s)")


if __name__ == "__main__":
    main()
