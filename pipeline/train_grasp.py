"""DVC stage `train_grasp`: GraspNet by supervised learning (BCE, eq. 1) on the grasp store, plus closed-loop
top-1 grasp success in simulation on held-out scenes of test objects."""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path

from epg.models.configuration import ModelSettings
from epg.models.factory import build_graspnet
from epg.sim.config import SimSettings
from epg.tracking import mlflow_run
from epg.train.closed_loop import closed_loop_grasp_success
from epg.train.datasets import GraspCropDataset, StoreArrays
from epg.train.fit import fit, write_json
from epg.train.modules import GraspNetModule
from epg.train.settings import TrainSettings
from pipeline.params import load_params, section


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--store", default="data/grasps.zarr")
    ap.add_argument("--out", default="data/models/graspnet.pt")
    ap.add_argument("--reports", default="reports/train_grasp")
    ap.add_argument("--no-mlflow", action="store_true")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ts = section(params, "train_grasp", TrainSettings)
    ms = section(params, "model", ModelSettings)
    arrays = StoreArrays(args.store, ts.val_fraction, ts.seed)
    if arrays.image_size != ms.image_size or arrays.image_size != sim_s.image_size:
        raise ValueError(f"params.yaml: model.image_size={ms.image_size} and sim.image_size={sim_s.image_size} must "
                         f"equal the store's image size {arrays.image_size} ({args.store})")
    augment = (not ms.equivariant) if ts.augment is None else ts.augment
    crop = ts.crop_px or arrays.image_size
    steps = ts.steps_per_epoch or max(1, len(arrays.obs_of("train")) // ts.batch_size)
    train_ds = GraspCropDataset(arrays, "train", ts.crop_px, ts.max_labels_per_crop, augment,
                                steps * ts.batch_size, ts.seed)
    # validation on whole held-out observations (no crop): every labelled entry of them counts
    val_ds = GraspCropDataset(arrays, "val", 0, 8192, False, None, ts.seed + 1)
    settings = {"sim": asdict(sim_s), "train_grasp": asdict(ts), "model": asdict(ms), "augment": augment,
                "crop_px": crop, "profile": params["profile"]}
    reports = Path(args.reports)
    with mlflow_run("train_grasp", settings) if not args.no_mlflow else _null() as run:
        module = GraspNetModule(build_graspnet(ms), ts.lr, ts.weight_decay)
        result = fit(module, train_ds, val_ds, ts, ms, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        last = result["history"][-1]
        metrics = {k: last[k] for k in ("val_bce", "val_accuracy", "val_auc", "val_ece")}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       stopped_on_nan=result["stopped_on_nan"])
        if ts.closed_loop_scenes:
            from epg.models.checkpoint import load_checkpoint

            net, _ = load_checkpoint(args.out)
            metrics.update(closed_loop_grasp_success(net, sim_s, ts.closed_loop_counts, ts.closed_loop_scenes))
        write_json(reports / "metrics.json", metrics)
        write_json(reports / "settings.json", settings)
        if run:
            import mlflow

            mlflow.log_metrics({k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))})
            mlflow.log_artifact(args.out)
    print("[train_grasp] " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                       for k, v in metrics.items()))


class _null:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


if __name__ == "__main__":
    main()
