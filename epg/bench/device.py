"""GraspNet training-step time on the CPU and, where torch sees one, on a CUDA GPU.

``python -m epg.bench.device`` prints seconds per training step (forward + BCE + backward + Adam) of the default
GraspNet at the default training batch (8 crops of 64 px) and on whole 128 px images, per device. On a GPU machine
run it before `dvc exp run -S profile=paper` (training uses the GPU there by itself: ``accelerator: auto``).
"""

from __future__ import annotations

import argparse
import time

import torch
import torch.nn.functional as F

from epg.models import ModelSettings, build_model


def median_step_s(step, device: torch.device, repeats: int) -> float:
    """Median seconds of ``repeats`` calls of ``step()`` after one warm-up call (allocations, cuDNN autotuning)."""
    step()
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        step()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def train_step_s(device: torch.device, size: int, batch: int, repeats: int, equivariant: bool = True) -> float:
    net = build_model("graspnet", ModelSettings(image_size=128, equivariant=equivariant)).to(device).train()
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    x = torch.rand(batch, 1, size, size, device=device) * 0.05
    target = torch.zeros(batch, 18, size, size, device=device)

    def step() -> None:
        opt.zero_grad(set_to_none=True)
        F.binary_cross_entropy_with_logits(net(x), target).backward()
        opt.step()

    return median_step_s(step, device, repeats)


def critic_step_s(device: torch.device, size: int, batch: int, repeats: int) -> float:
    """Seconds per CriticNet training step (forward + MSE + backward + Adam) on ``batch`` whole 4-map inputs."""
    net = build_model("criticnet", ModelSettings(image_size=128)).to(device).train()
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    x = torch.rand(batch, 4, size, size, device=device)
    y = torch.zeros(batch, device=device)

    def step() -> None:
        opt.zero_grad(set_to_none=True)
        F.mse_loss(torch.sigmoid(net(x)).reshape(-1), y).backward()
        opt.step()

    return median_step_s(step, device, repeats)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    devices = [torch.device("cpu")] + ([torch.device("cuda")] if torch.cuda.is_available() else [])
    if len(devices) == 1:
        print("no CUDA GPU visible to torch: CPU only")
    for device in devices:
        name = torch.cuda.get_device_name(0) if device.type == "cuda" else f"cpu, {args.threads} threads"
        for size, batch in ((64, 8), (128, 8)):
            s = train_step_s(device, size, batch, args.repeats)
            print(f"{name:32s} GraspNet train step, batch {batch} x {size} px: {s * 1000:8.1f} ms")
        for batch in (16, 128):  # default (48 px crops) and paper (whole 128 px images) batches
            size = 48 if batch == 16 else 128
            s = critic_step_s(device, size, batch, args.repeats)
            print(f"{name:32s} CriticNet train step, batch {batch} x {size} px: {s * 1000:8.1f} ms")


if __name__ == "__main__":
    main()
