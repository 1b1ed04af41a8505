"""Run by tests/train/test_ddp.py as a script (Lightning's DDP starts it once more per extra rank): trains a tiny
CriticNet with strategy ddp on 2 CPU processes and writes, per rank, a fingerprint of every training sample it
drew, so that the test can check that the ranks' samples are disjoint and make up the epoch's items."""

import hashlib
import json
import sys
from pathlib import Path

import torch

from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet
from epg.train.datamodule import GraspDataModule
from epg.train.fit import fit
from epg.train.modules import CriticNetModule
from epg.train.settings import TrainSettings

SETTINGS = TrainSettings(epochs=2, steps_per_epoch=3, batch_size=4, crop_px=16, val_fraction=0.3, threads=1,
                         accelerator="cpu", strategy="ddp", devices=2)
TINY = ModelSettings(image_size=32, critic_widths=(2,))


def fingerprint(maps: torch.Tensor) -> str:
    return hashlib.sha1(maps.numpy().tobytes()).hexdigest()[:12]


class Recording(CriticNetModule):
    def __init__(self, *a, out: Path):
        super().__init__(*a)
        self.out, self.seen = out, {}

    def training_step(self, batch, batch_idx):
        maps, _ = batch
        self.seen.setdefault(str(self.current_epoch), []).extend(fingerprint(m) for m in maps)
        return super().training_step(batch, batch_idx)

    def on_train_end(self) -> None:
        (self.out / f"rank{self.global_rank}.json").write_text(json.dumps(self.seen))


if __name__ == "__main__":
    store, out = sys.argv[1], Path(sys.argv[2])
    module = Recording(build_criticnet(TINY), SETTINGS.lr, SETTINGS.weight_decay, out=out)
    fit(module, GraspDataModule(store, SETTINGS, "critic", augment=False), SETTINGS, TINY, out / "critic.pt",
        out / "curve.csv", None)
