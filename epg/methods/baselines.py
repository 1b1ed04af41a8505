"""The baselines' family: Xu et al. 2021, Wang et al. 2022 (trained in our simulator, ``epg.baselines``) and the
paper's two mixed rows, with the stages that train them."""

from __future__ import annotations

from epg.methods.epg import EPG_LOADER
from epg.methods.spec import Keys, Net, Row, Stage

BASELINE_LOADER = "epg.baselines.nets:BaselineNets.load"
# the grasp threshold: calibrated by the training stage on held-out training scenes and kept in the checkpoint
# (``epg.baselines.gate``); baselines.grasp_q_threshold where calibration is off or has too few trials
THRESHOLD = dict(threshold="baselines.grasp_q_threshold",
                 threshold_settings="epg.baselines.settings:BaselineSettings")
XU, WANG = "data/models/baselines/xu2021.pt", "data/models/baselines/wang2022.pt"
MIXED_PUSHNET = "data/models/baselines/pushnet_wang_grasp.pt"


def _baseline_row(method: str, label: str, order: int, path: str, table_i: dict, table_ii: dict,
                  table_iii: tuple[int, ...], border_occupancy: float) -> Row:
    """Xu et al. 2021 / Wang et al. 2022: its own grasp and push Q (one checkpoint), on every task; on the
    constrained task also its code's border-occupancy gate (``epg.baselines.occupancy``)."""
    return Row(method, label, label, order, ("goal", "clearing", "constrained"), (Net(method, path, BASELINE_LOADER),),
               "epg.baselines.factory:q_policy", **THRESHOLD, threshold_net=method, no_push_tasks=("goal", "clearing"),
               paper_table_i=table_i, paper_table_ii=table_ii, paper_table_iii=table_iii,
               trained_by=(f"train_baseline_{method}",), border_occupancy=border_occupancy,
               notes="epg.report.training_notes:baseline_note", gated=True, pictures=2)


ROWS = {
    "xu2021": _baseline_row(
        "xu2021", "Xu et al. 2021", 10, XU,
        {10: (43.5, 49.9), 15: (33.9, 41.7), 20: (25.6, 40.8), 25: (24.6, 42.5)},
        {10: ((60.8, 60.6), (40.7, 40.8)), 15: ((57.5, 56.2), (29.3, 27.2)), 20: ((55.2, 51.1), (18.9, 17.9)),
         25: ((51.0, 51.4), (13.8, 14.6))},
        (9, 4, 4, 5, 4, 3, 4, 4), border_occupancy=0.3),  # Xu's main.py l. 212
    "wang2022": _baseline_row(
        "wang2022", "Wang et al. 2022", 20, WANG,
        {10: (54.7, 42.9), 15: (47.9, 28.5), 20: (42.2, 27.9), 25: (39.2, 27.7)},
        {10: ((56.0, 54.1), (38.9, 35.2)), 15: ((59.5, 59.3), (31.6, 31.0)), 20: ((59.1, 57.6), (23.7, 22.5)),
         25: ((54.6, 60.2), (16.0, 23.8))},
        (6, 7, 6, 5, 3, 4, 4, 5), border_occupancy=0.1),  # Wang's main.py l. 219
    "wang_grasp_epg_push": Row(
        "wang_grasp_epg_push", "Wang (grasp) + EPG (push)", "Wang (grasp) + ours (push)", 30, ("goal",),
        (Net("wang2022", WANG, BASELINE_LOADER), Net("pushnet", MIXED_PUSHNET, EPG_LOADER)),
        "epg.baselines.factory:wang_grasp_epg_push_policy", **THRESHOLD, threshold_net="wang2022",
        gain_reference="wang2022_no_push",
        paper_table_i={10: (56.1, 54.5), 15: (50.2, 55.1), 20: (55.2, 33.0), 25: (49.5, 34.7)},
        trained_by=("train_baseline_wang2022", "train_push_wang_grasp"),
        notes="epg.report.training_notes:mixed_push_note",
        push_check="against Wang's grasp module (Wang (grasp) + EPG (push))"),
    "epg_grasp_wang_push": Row(
        "epg_grasp_wang_push", "Wang (push) + EPG (grasp)", "Wang (push) + ours (grasp)", 40, ("goal",),
        (Net("wang2022", WANG, BASELINE_LOADER), Net("graspnet", "data/models/graspnet.pt", EPG_LOADER),
         Net("criticnet", "data/models/criticnet_finetuned.pt", EPG_LOADER)),
        "epg.baselines.factory:epg_grasp_wang_push_policy", gain_reference="epg_no_push",
        threshold_net="criticnet",  # EPG's calibrated CriticNet threshold (train_push)
        paper_table_i={10: (90.6, 72.9), 15: (89.0, 77.1), 20: (87.5, 79.4), 25: (82.4, 81.3)},
        trained_by=("train_baseline_wang2022", "train_grasp", "train_critic", "train_push"),
        notes="epg.report.training_notes:mixed_grasp_note"),
}


def _baseline(method: str) -> Stage:
    reports = f"reports/baselines/{method}"
    return Stage(f"train_baseline_{method}", "pipeline.train_baseline",
                 ("--method", method, "--label", ROWS[method].label, "--store", "data/grasps.zarr", "--out",
                  f"data/models/baselines/{method}.pt", "--reports", reports),
                 ("sim", "push.reach_m", Keys("baselines", but=("mixed_push_steps", "workers"))),
                 data=("data/grasps.zarr",),  # the warm start's trials (baselines.warm_start_steps)
                 outs=(f"data/models/baselines/{method}.pt",),
                 reports=(f"{reports}/settings.json", f"{reports}/curve.png"), metrics=(f"{reports}/metrics.json",),
                 plots=(f"{reports}/curve.csv",),
                 comment=f"{ROWS[method].label}, trained in our simulator (epg/baselines/train.py)")


_MIXED = "reports/baselines/pushnet_wang_grasp"
STAGES = [
    _baseline("xu2021"),
    _baseline("wang2022"),
    Stage("train_push_wang_grasp", "pipeline.train_push_baseline_grasp",
          ("--grasp", WANG, "--out", MIXED_PUSHNET, "--reports", _MIXED),
          ("sim", "model", "baselines.mixed_push_steps",
           Keys("push", but=("tau", "steps", "critic_lr", "critic_batch_size", "workers", "accelerator",
                             "calibration_targets", "calibration_min_objects", "calibration_max_objects"))),
          data=(WANG,), outs=(MIXED_PUSHNET,),
          reports=(f"{_MIXED}/settings.json", f"{_MIXED}/push_gain.json", f"{_MIXED}/curve.png", f"{_MIXED}/episodes"),
          metrics=(f"{_MIXED}/metrics.json",),
          plots=(f"{_MIXED}/curve.csv",),
          comment="Table I's \"Wang (grasp) + ours (push)\": our bandit against Wang's grasp module, then its "
                  "push-gain check"),
]
