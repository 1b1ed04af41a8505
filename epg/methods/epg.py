"""EPG's family: the paper's method ("Ours") and its non-equivariant twins ("Ours (non-equi + data aug)"), with the
stages that collect the grasp data and train them (step 1: GraspNet and CriticNet; step 2: the PushNet bandit)."""

from __future__ import annotations

from epg.methods.spec import Keys, Net, Row, Stage

EPG_LOADER = "epg.models.checkpoint:load_for_inference"
VARIANT_TWIN = ("pipeline.variant", "--method", "epg_non_equi", "--set", "model.equivariant=false", "--")


def _epg_nets(folder: str) -> tuple[Net, ...]:
    return (Net("graspnet", f"{folder}/graspnet.pt", EPG_LOADER),
            Net("criticnet", f"{folder}/criticnet_finetuned.pt", EPG_LOADER),
            Net("pushnet", f"{folder}/pushnet.pt", EPG_LOADER))


ROWS = {
    "epg_non_equi": Row(
        "epg_non_equi", "EPG, non-equivariant twins + rotation augmentation", "Ours (non-equi + data aug)", 50,
        ("goal",), _epg_nets("data/models/twins"), "epg.policy.factory:epg_policy", no_push_tasks=("goal",),
        paper_table_i={10: (81.2, 49.8), 15: (82.5, 49.8), 20: (81.0, 56.3), 25: (74.6, 55.9)},
        trained_by=("train_grasp_twin", "train_critic_twin", "train_push_twin"),
        config_method="epg",  # EPG's policy on the twins' checkpoints
        threshold_net="criticnet",  # the twin CriticNet's score of a push.tau chance, calibrated by train_push
        notes="epg.report.training_notes:twin_note", push_check="non-equivariant twin"),
    "epg": Row(
        "epg", "EPG", "Ours (EPG)", 60, ("goal", "clearing", "constrained"), _epg_nets("data/models"),
        "epg.policy.factory:epg_policy", no_push_tasks=("goal", "clearing", "constrained"), mask_variants=True,
        paper_table_i={10: (97.0, 77.6), 15: (95.1, 69.0), 20: (95.0, 65.2), 25: (92.0, 57.2)},
        paper_table_ii={10: ((83.0, 97.5), (69.2, 93.9)), 15: ((83.3, 97.6), (62.0, 91.1)),
                        20: ((83.6, 97.7), (53.2, 91.1)), 25: ((80.4, 97.8), (35.5, 87.8))},
        paper_table_iii=(10, 10, 9, 8, 7, 10, 9, 8), trained_by=("train_grasp", "train_critic", "train_push"),
        main=True, push_check="EPG (C6)",
        threshold_net="criticnet"),  # CriticNet's score of a push.tau chance of success, calibrated by train_push
}

# train_push reads every push key but workers (tau: the chance its calibration of CriticNet's threshold aims at);
# executor is left out too: the results do not depend on where the check runs (change them and rerun with
# `dvc repro -f` to use them)
_PUSH_PARAMS = ("sim", "model", Keys("push", but=("workers",)))


def _step1(name: str, module: str, folder: str, reports: str, params: tuple, extra_reports: tuple[str, ...],
           wrapper: tuple[str, ...] = (), comment: str = "") -> Stage:
    variant = ("params.yaml",) if wrapper else ()
    net = "graspnet" if "grasp" in module else "criticnet"
    return Stage(name, module, ("--store", "data/grasps.zarr", "--out", f"{folder}/{net}.pt", "--reports", reports),
                 params, data=("data/grasps.zarr",), outs=(f"{folder}/{net}.pt",),
                 reports=tuple(f"{reports}/{f}" for f in ("settings.json", *variant, *extra_reports, "curve.png")),
                 metrics=(f"{reports}/metrics.json",), plots=(f"{reports}/curve.csv",), wrapper=wrapper,
                 comment=comment)


def _push(name: str, folder: str, reports: str, wrapper: tuple[str, ...] = (), comment: str = "") -> Stage:
    variant = ("params.yaml",) if wrapper else ()
    return Stage(name, "pipeline.train_push",
                 ("--graspnet", f"{folder}/graspnet.pt", "--criticnet", f"{folder}/criticnet.pt", "--out",
                  f"{folder}/pushnet.pt", "--critic-out", f"{folder}/criticnet_finetuned.pt", "--reports", reports),
                 _PUSH_PARAMS, data=(f"{folder}/graspnet.pt", f"{folder}/criticnet.pt"),
                 outs=(f"{folder}/pushnet.pt", f"{folder}/criticnet_finetuned.pt"),
                 reports=tuple(f"{reports}/{f}" for f in ("settings.json", *variant, "push_gain.json", "curve.png",
                                                          "episodes")),
                 metrics=(f"{reports}/metrics.json",), plots=(f"{reports}/curve.csv",), wrapper=wrapper,
                 comment=comment)


STUDY_LABELS = (1000, 10000)
"""The sample-efficiency study's training sizes (labelled grasps), beside the full store (``train_grasp`` and
``train_grasp_twin``). Stage names carry the sizes, so they are the same in every profile: the paper profile's
study is these two sizes and its full store. Two sizes rather than four (1k, 3k, 10k, 30k) to keep the default
run near its hour; add sizes here and run ``epg-pipeline-yaml``."""


STUDY_NETS = (("c6", "epg", ()), ("twin", "epg_non_equi", ("--set", "model.equivariant=false")))
"""The study's GraspNets: (tag, the row whose GraspNet it is, the variant's settings). Its full-store point is that
row's GraspNet training (the first of its ``trained_by``)."""


def study_stages() -> list[Stage]:
    """GraspNet, equivariant and twin, on a fixed random subset of ``n`` training labels for each ``n`` of
    ``STUDY_LABELS``: ``train_grasp`` with ``train_grasp.train_labels=n`` (early stopping as usual; the same
    validation scenes and closed-loop check)."""
    out = []
    for n in STUDY_LABELS:
        for tag, method, extra in STUDY_NETS:
            folder, reports = f"data/models/study/{tag}_{n}", f"reports/study/{tag}_{n}"
            wrapper = ("pipeline.variant", "--method", method, "--set", f"train_grasp.train_labels={n}", *extra,
                       "--")
            out.append(_step1(f"study_grasp_{tag}_{n}", "pipeline.train_grasp", folder, reports,
                              ("sim", "model", "train_grasp"), (), wrapper,
                              f"sample-efficiency study: GraspNet ({tag}) on {n} labels"))
    return out


_TWIN = "Table I's non-equivariant row: {} with model.equivariant=false"
STAGES = [
    Stage("collect", "pipeline.collect", ("--out", "data/grasps.zarr", "--report", "reports/collect"),
          ("sim", Keys("collect", but=("workers", "commit_every"))), outs=("data/grasps.zarr",),
          reports=("reports/collect/README.md", "reports/collect/positive_rates.json", "reports/collect/pictures"),
          metrics=("reports/collect/metrics.json",), persist=("data/grasps.zarr",),
          comment="persists, so that a killed run resumes; the store does not depend on executor nor collect.workers"),
    _step1("train_grasp", "pipeline.train_grasp", "data/models", "reports/train_grasp",
           ("sim", "model", "train_grasp"), ()),
    _step1("train_critic", "pipeline.train_critic", "data/models", "reports/train_critic",
           ("sim.image_size", "model", "train_critic"), ("calibration.json", "calibration.png")),
    _push("train_push", "data/models", "reports/train_push"),
    _step1("train_grasp_twin", "pipeline.train_grasp", "data/models/twins", "reports/twins/train_grasp",
           ("sim", "model", "train_grasp"), (), VARIANT_TWIN, _TWIN.format("train_grasp")),
    _step1("train_critic_twin", "pipeline.train_critic", "data/models/twins", "reports/twins/train_critic",
           ("sim.image_size", "model", "train_critic"), ("calibration.json", "calibration.png"), VARIANT_TWIN,
           _TWIN.format("train_critic")),
    _push("train_push_twin", "data/models/twins", "reports/twins/train_push", VARIANT_TWIN,
          _TWIN.format("train_push")),
    *study_stages(),
]
