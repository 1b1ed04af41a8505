"""DVC stage `train_grasp`: GraspNet by supervised learning (BCE, eq. 1) on the grasp store, plus closed-loop
top-1 grasp success in simulation on held-out scenes of test objects."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from epg.models.checkpoint import load_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_graspnet
from epg.sim.config import SimSettings
from epg.train.closed_loop import closed_loop_grasp_success
from epg.train.datamodule import GraspDataModule
from epg.train.fit import fit, seed_everything
from epg.train.modules import GraspNetModule
from epg.train.settings import TrainSettings
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params, section


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, store="data/grasps.zarr", out="data/models/graspnet.pt",
                        reports="reports/train_grasp").parse_args(argv)
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ts = section(params, "train_grasp", TrainSettings)
    ms = section(params, "model", ModelSettings)
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    data = GraspDataModule(args.store, ts, "grasp", augment)
    arrays = data.arrays
    if arrays.image_size != ms.image_size or arrays.image_size != sim_s.image_size:
        raise ValueError(f"params.yaml: model.image_size={ms.image_size} and sim.image_size={sim_s.image_size} must "
                         f"equal the store's image size {arrays.image_size} ({args.store})")
    settings = {"sim": asdict(sim_s), "train_grasp": asdict(ts), "model": asdict(ms), "augment": augment,
                "profile": params["profile"]}
    reports = Path(args.reports)
    with tracked("train_grasp", settings, not args.no_mlflow) as run:
        seed_everything(ts.seed)  # before the net is built: its initial weights are seeded too
        module = GraspNetModule(build_graspnet(ms), ts.lr, ts.weight_decay)
        result = fit(module, data, ts, ms, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        last = result["history"][-1]
        metrics = {k: last[k] for k in ("val_bce", "val_accuracy", "val_auc", "val_ece")}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       stopped_on_nan=result["stopped_on_nan"])
        if ts.closed_loop_scenes:
            net, _ = load_checkpoint(args.out)
            metrics.update(closed_loop_grasp_success(net, sim_s, ts.closed_loop_counts, ts.closed_loop_scenes))
        finish("train_grasp", run, metrics, reports, settings, artifacts=(args.out,))


if __name__ == "__main__":
    main()
