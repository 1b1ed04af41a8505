"""DVC stage `train_critic`: CriticNet by supervised learning (MSE, eq. 2) on the grasp store; reports how well
its score ranks grasps (AUC) and its calibration."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from epg.models.factory import build_criticnet
from epg.report.curves import plot_reliability
from epg.sim.config import SimSettings
from epg.train.datamodule import GraspDataModule
from epg.train.modules import CriticNetModule
from epg.train.settings import CriticTrainSettings
from pipeline.common import stage_parser, write_json
from pipeline.params import load_params, model_settings, section
from pipeline.training import training_run


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, store="data/grasps.zarr", out="data/models/criticnet.pt",
                        reports="reports/train_critic").parse_args(argv)
    params = load_params(args.params)
    ts = section(params, "train_critic", CriticTrainSettings)
    image_size = section(params, "sim", SimSettings).image_size  # the stage's one sim param (dvc.yaml)
    ms = model_settings(params, image_size)
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    data = GraspDataModule(args.store, ts, "critic", augment)
    if data.arrays.image_size != image_size:
        raise ValueError(f"{args.params}: sim.image_size={image_size} but the store {args.store} holds "
                         f"{data.arrays.image_size} px images; rerun `dvc repro collect`")
    settings = {"train_critic": asdict(ts), "model": asdict(ms), "augment": augment}
    with training_run("train_critic", args, params, settings, ts, ms,
                      lambda: CriticNetModule(build_criticnet(ms), ts.lr, ts.weight_decay), data,
                      ("val_mse", "val_accuracy", "val_auc", "val_ece", "val_positive_rate")) as t:
        t.metrics["crop_px"] = ts.crop_px
        reports = Path(args.reports)
        table = t.module.calibration_tables[t.kept]  # the epoch whose net the checkpoint holds
        write_json(reports / "calibration.json", table)
        plot_reliability(table, reports / "calibration.png",
                         f"{type(t.module.net).__name__}: held-out grasps")


if __name__ == "__main__":
    main()
