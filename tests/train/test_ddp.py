"""Training on more than one device: each DDP rank's share of every epoch is deterministic and disjoint from the
others', the shares make up the single-device epoch, and a real 2-process DDP run (CPU, gloo) of the stage script
trains with each rank taking its own steps and writes one checkpoint and one set of reports."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from epg.train.datamodule import GraspDataModule
from epg.train.sampling import EpochSampler
from epg.train.settings import TrainSettings

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("n_items,length", [(50, 12), (23, 23), (10, 25)])
def test_ranks_share_each_epoch_without_overlap(n_items, length):
    single = EpochSampler(n_items, length, seed=4)
    for epoch in (0, 1, 5):
        shares = [EpochSampler(n_items, length, 4, rank, 2).rank_items(epoch) for rank in range(2)]
        assert len(shares[0]) == len(shares[1]) == length // 2  # as many steps on every rank
        interleaved = np.stack(shares, 1).ravel()
        assert np.array_equal(interleaved, single.items_of(epoch)[:len(interleaved)])
        if length <= n_items:  # within one permutation no item comes twice: the ranks' items are disjoint
            assert not set(shares[0]) & set(shares[1])
        again = EpochSampler(n_items, length, 4, 1, 2).rank_items(epoch)
        assert np.array_equal(again, shares[1])


def test_the_datamodule_gives_each_rank_steps_per_epoch_batches(synthetic_store):
    s = TrainSettings(steps_per_epoch=3, batch_size=4, crop_px=16, val_fraction=0.3)
    data = GraspDataModule(synthetic_store, s, "critic", augment=False)
    ranks = [data.sampler_for(r, 2) for r in range(2)]
    assert [len(r) for r in ranks] == [12, 12] and len(data.train_sampler) == 12
    assert not set(ranks[0].rank_items(0)) & set(ranks[1].rank_items(0))
    with pytest.raises(ValueError, match="strategy: ddp"):
        TrainSettings(devices=2).validate()
    with pytest.raises(ValueError, match="strategy must be one of"):
        TrainSettings(strategy="fsdp2").validate()


def test_two_ddp_ranks_train_on_disjoint_samples_that_make_up_each_epoch(synthetic_store, tmp_path, python):
    """A real 2-process DDP fit: what each rank trained on, per epoch, against the items its sampler was to give."""
    from ddp_driver import SETTINGS, fingerprint  # tests/train/ is on the path of its tests

    # the project is importable through its editable install (no PYTHONPATH: the fixture's children cannot apply it)
    run = python(ROOT / "tests" / "train" / "ddp_driver.py", synthetic_store, tmp_path, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    seen = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in range(2)]
    data = GraspDataModule(synthetic_store, SETTINGS, "critic", augment=False)
    for epoch in ("0", "1"):
        a, b = seen[0][epoch], seen[1][epoch]
        assert len(a) == len(b) == SETTINGS.steps_per_epoch * SETTINGS.batch_size
        assert not set(a) & set(b)  # no sample on both ranks
        # together they are the epoch's items of the single stream, dealt out between the ranks
        stream = data.sampler_for(0, 2).items_of(int(epoch))
        expected = {fingerprint(data.train_ds[int(epoch) * data.n_train + int(i)][0]) for i in stream}
        assert set(a) | set(b) == expected


def test_a_two_process_ddp_run_of_the_stage(synthetic_store, tmp_path, python):
    params = {"profile": "default", "sim": {"image_size": 32},
              "model": {"critic_widths": [2], "grasp_widths": [4, 4]},
              "train_critic": {"epochs": 2, "steps_per_epoch": 3, "batch_size": 4, "crop_px": 16, "val_fraction": 0.3,
                               "threads": 1, "accelerator": "cpu", "strategy": "ddp", "devices": 2}}
    pfile = tmp_path / "params.yaml"
    pfile.write_text(yaml.safe_dump(params))
    out, reports = tmp_path / "critic.pt", tmp_path / "reports"
    run = python("-m", "pipeline.train_critic", "--params", pfile, "--store", synthetic_store, "--out", out,
                 "--reports", reports, "--no-mlflow", timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "GLOBAL_RANK: 1, MEMBER: 2/2" in run.stdout + run.stderr  # Lightning started the second rank
    assert out.exists()
    metrics = json.loads((reports / "metrics.json").read_text())
    assert metrics["epochs_done"] == 2 and np.isfinite(metrics["val_mse"])
    rows = (reports / "curve.csv").read_text().splitlines()
    steps = [int(r.split(",")[1]) for r in rows[1:]]
    assert steps == [3, 6]  # each rank ran its own 3 steps per epoch (not 6: Lightning did not re-shard them)
