"""DVC stage `train_grasp`: GraspNet by supervised learning (BCE, eq. 1) on the grasp store, plus closed-loop
top-1 grasp success in simulation on held-out scenes of test objects."""

from __future__ import annotations

from dataclasses import asdict

from epg.devices import resolve_device
from epg.evaluation.closed_loop import closed_loop_grasp_success
from epg.models.checkpoint import load_checkpoint
from epg.models.factory import build_graspnet
from epg.sim.config import SimSettings
from epg.train.datamodule import GraspDataModule
from epg.train.modules import GraspNetModule
from epg.train.settings import GraspTrainSettings
from pipeline.common import stage_parser
from pipeline.params import load_params, model_settings, section
from pipeline.training import training_run


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, store="data/grasps.zarr", out="data/models/graspnet.pt",
                        reports="reports/train_grasp").parse_args(argv)
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ts = section(params, "train_grasp", GraspTrainSettings)
    ms = model_settings(params, sim_s.image_size)
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    data = GraspDataModule(args.store, ts, "grasp", augment)
    if data.arrays.image_size != sim_s.image_size:
        raise ValueError(f"{args.params}: sim.image_size={sim_s.image_size} but the store {args.store} holds "
                         f"{data.arrays.image_size} px images; rerun `dvc repro collect`")
    settings = {"sim": asdict(sim_s), "train_grasp": asdict(ts), "model": asdict(ms), "augment": augment}
    with training_run("train_grasp", args, params, settings, ts, ms,
                      lambda: GraspNetModule(build_graspnet(ms), ts.lr, ts.weight_decay), data,
                      ("val_bce", "val_accuracy", "val_auc", "val_ece")) as t:
        t.metrics["train_labels"] = int(len(data.arrays.grasps_of("train")))  # the study's x axis
        if ts.closed_loop_scenes:
            net, _ = load_checkpoint(args.out)
            net = net.to(resolve_device(ts.accelerator))
            t.metrics.update(closed_loop_grasp_success(net, sim_s, ts.closed_loop_counts, ts.closed_loop_scenes))


if __name__ == "__main__":
    main()
