"""Benchmark of the ``precision`` settings (``epg.precision``): float32 against bfloat16 mixed precision for the
passes that the settings put in bfloat16, on freshly built nets of the default sizes.

Run: ``python -m epg.bench.precision`` (``--repeats``, ``--threads``). Prints, for each pass, the median time in
``fp32`` and ``bf16``, the speed-up, and how far the bf16 outputs are from the fp32 ones:

* PushNet's bandit update (C6 and twin; forward, Huber loss, backward, Adam; ``push.batch_size`` and
  ``push.twin_batch_size`` transitions): ``push.precision``;
* GraspNet's and CriticNet's training step (C6; batch and crop of ``train_grasp``/``train_critic``):
  ``train_grasp.precision``, ``train_critic.precision``;
* a baseline's 18-orientation grasp Q maps of one observation (no gradient): ``baselines.precision``.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable

import torch
import torch.nn.functional as F

from epg.baselines.network import GoalQNet
from epg.bench.nets import median_time
from epg.models.criticnet import CRITIC_INPUTS
from epg.models.factory import build_criticnet, build_graspnet, build_pushnet
from epg.precision import PRECISIONS, autocast


def _train_step(net: torch.nn.Module, inputs: Callable[[], tuple], precision: str) -> Callable[[], torch.Tensor]:
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)

    def step() -> torch.Tensor:
        with autocast(precision):
            out = net(*inputs())
        flat = out.float().reshape(out.shape[0], -1)[:, :64]
        loss = F.huber_loss(flat, torch.zeros_like(flat))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return out.detach().float()

    return step


def main(argv: list[str] | None = None) -> None:
    from epg.sim.config import SimSettings
    from epg.train.push_settings import PushSettings
    from epg.train.settings import CriticTrainSettings, GraspTrainSettings
    from pipeline.params import load_params, model_settings, section

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    params = load_params(args.params)
    sim = section(params, "sim", SimSettings)
    ms = model_settings(params, sim.image_size)
    ps = section(params, "push", PushSettings)
    gs, cs = section(params, "train_grasp", GraspTrainSettings), section(params, "train_critic", CriticTrainSettings)
    size = sim.image_size
    gen = torch.Generator().manual_seed(0)

    def push_inputs(batch: int) -> Callable[[], tuple]:
        height = torch.rand(batch, 1, size, size, generator=gen) * 0.05
        labels = torch.zeros(batch, size, size, dtype=torch.int64)
        for k, (r, c) in enumerate(((30, 30), (70, 60), (40, 90))):
            labels[:, r:r + 20, c:c + 20] = k + 1
        target = torch.ones(batch, dtype=torch.int64)
        tmask = (labels == target[:, None, None]).float()[:, None]
        return lambda: (height, tmask, labels, target)

    cases: list[tuple[str, Callable[[str], Callable[[], torch.Tensor]]]] = []
    for equivariant, batch in ((True, ps.batch_size), (False, ps.twin_batch_size)):
        name = f"PushNet update ({'C6' if equivariant else 'twin'}, batch {batch})"
        m, x = dataclasses.replace(ms, equivariant=equivariant), push_inputs(batch)
        cases.append((name, lambda p, m=m, x=x: _train_step(build_pushnet(m).train(), x, p)))
    grasp_x = torch.rand(gs.batch_size, 1, gs.crop_px, gs.crop_px, generator=gen) * 0.05
    cases.append((f"GraspNet training step (C6, batch {gs.batch_size}, {gs.crop_px} px)",
                  lambda p: _train_step(build_graspnet(ms).train(), lambda: (grasp_x,), p)))
    critic_x = torch.rand(cs.batch_size, len(CRITIC_INPUTS), cs.crop_px, cs.crop_px, generator=gen)
    cases.append((f"CriticNet training step (C6, batch {cs.batch_size}, {cs.crop_px} px)",
                  lambda p: _train_step(build_criticnet(ms).train(), lambda: (critic_x,), p)))
    height = torch.rand(size, size, generator=gen) * 0.05
    goal = torch.zeros(size, size)
    goal[40:60, 40:60] = 1
    angles = torch.arange(18, dtype=torch.float32) * torch.pi / 18

    def q_maps(p: str) -> Callable[[], torch.Tensor]:
        torch.manual_seed(0)
        net = GoalQNet(precision=p).eval()
        return lambda: torch.no_grad()(net.q_maps)(height, goal, angles)

    cases.append(("baseline Q maps (18 orientations, no gradient)", q_maps))
    print(f"precision benchmark: {args.threads} threads, median of {args.repeats}; CPU bf16 instructions: "
          f"{_cpu_bf16()}")
    for name, make in cases:
        times, outs = {}, {}
        for p in PRECISIONS:
            torch.manual_seed(0)
            fn = make(p)
            outs[p] = fn()
            times[p] = median_time(fn, args.repeats)
        scale = float(outs["fp32"].abs().max()) or 1.0
        diff = float((outs["fp32"] - outs["bf16"]).abs().max()) / scale
        print(f"  {name}: fp32 {1000 * times['fp32']:.0f} ms, bf16 {1000 * times['bf16']:.0f} ms "
              f"({times['fp32'] / times['bf16']:.2f}x); first outputs differ by {diff:.1e} of their largest")


def _cpu_bf16() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read()
    except OSError:
        return "unknown"
    found = [f for f in ("avx512_bf16", "amx_bf16") if f in flags]
    return ", ".join(found) or "none (bf16 may be slower than fp32 here)"


if __name__ == "__main__":
    main()
