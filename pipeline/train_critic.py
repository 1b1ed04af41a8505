"""DVC stage `train_critic`: CriticNet by supervised learning (MSE, eq. 2) on the grasp store; reports how well
its score ranks grasps (AUC) and its calibration."""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path

from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet
from epg.tracking import mlflow_run
from epg.train.datasets import CriticDataset, StoreArrays
from epg.train.fit import fit, write_json
from epg.train.modules import CriticNetModule
from epg.train.settings import TrainSettings
from pipeline.params import load_params, section

VAL_SAMPLES = 2000


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--store", default="data/grasps.zarr")
    ap.add_argument("--out", default="data/models/criticnet.pt")
    ap.add_argument("--reports", default="reports/train_critic")
    ap.add_argument("--no-mlflow", action="store_true")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    ts = section(params, "train_critic", TrainSettings)
    ms = section(params, "model", ModelSettings)
    arrays = StoreArrays(args.store, ts.val_fraction, ts.seed)
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    steps = ts.steps_per_epoch or max(1, len(arrays.grasps_of("train")) // ts.batch_size)
    train_ds = CriticDataset(arrays, "train", ts.crop_px, augment, steps * ts.batch_size, ts.seed)
    n_val = min(VAL_SAMPLES, len(arrays.grasps_of("val")))
    val_ds = CriticDataset(arrays, "val", ts.crop_px, False, n_val, ts.seed + 1)
    settings = {"train_critic": asdict(ts), "model": asdict(ms), "augment": augment, "profile": params["profile"]}
    reports = Path(args.reports)
    with mlflow_run("train_critic", settings) if not args.no_mlflow else _null() as run:
        module = CriticNetModule(build_criticnet(ms), ts.lr, ts.weight_decay)
        result = fit(module, train_ds, val_ds, ts, ms, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        last = result["history"][-1]
        metrics = {k: last[k] for k in ("val_mse", "val_accuracy", "val_auc", "val_ece", "val_positive_rate")}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       stopped_on_nan=result["stopped_on_nan"], crop_px=ts.crop_px)
        write_json(reports / "metrics.json", metrics)
        write_json(reports / "calibration.json", module.calibration_table)
        write_json(reports / "settings.json", settings)
        if run:
            import mlflow

            mlflow.log_metrics({k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))})
            mlflow.log_artifact(args.out)
    print("[train_critic] " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                        for k, v in metrics.items()))


class _null:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


if __name__ == "__main__":
    main()
