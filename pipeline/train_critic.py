"""DVC stage `train_critic`: CriticNet by supervised learning (MSE, eq. 2) on the grasp store; reports how well
its score ranks grasps (AUC) and its calibration."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet
from epg.report.curves import plot_reliability
from epg.train.datamodule import GraspDataModule
from epg.train.fit import fit, seed_everything
from epg.train.modules import CriticNetModule
from epg.train.settings import TrainSettings
from pipeline.common import finish, stage_parser, tracked, write_json
from pipeline.params import load_params, section


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, store="data/grasps.zarr", out="data/models/criticnet.pt",
                        reports="reports/train_critic").parse_args(argv)
    params = load_params(args.params)
    ts = section(params, "train_critic", TrainSettings)
    ms = section(params, "model", ModelSettings)
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    data = GraspDataModule(args.store, ts, "critic", augment)
    settings = {"train_critic": asdict(ts), "model": asdict(ms), "augment": augment, "profile": params["profile"]}
    reports = Path(args.reports)
    with tracked("train_critic", settings, not args.no_mlflow) as run:
        seed_everything(ts.seed)  # before the net is built: its initial weights are seeded too
        module = CriticNetModule(build_criticnet(ms), ts.lr, ts.weight_decay)
        result = fit(module, data, ts, ms, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        last = result["history"][-1]
        metrics = {k: last[k] for k in ("val_mse", "val_accuracy", "val_auc", "val_ece", "val_positive_rate")}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       stopped_on_nan=result["stopped_on_nan"], crop_px=ts.crop_px)
        write_json(reports / "calibration.json", module.calibration_table)
        plot_reliability(module.calibration_table, reports / "calibration.png",
                         f"{type(module.net).__name__}: held-out grasps")
        finish("train_critic", run, metrics, reports, settings, artifacts=(args.out,))


if __name__ == "__main__":
    main()
