"""reports/study/README.md: the sample-efficiency study. GraspNet, equivariant (C6) and twin, on fixed random subsets
of the store's training labels (the ``study_grasp_<net>_<labels>`` stages) beside the full store (``train_grasp``,
``train_grasp_twin``): validation AUC and closed-loop GSR with Wilson intervals, a log-axis plot, a csv for
`dvc plots show`, and the sentence that answers the study's question.

Its own stage, apart from ``report``: the study's trainings (two per size) are the longest optional part of the
default run, so Tables I-III can be regenerated without it (`dvc repro report`) and the study added later
(`dvc repro study_report`).
"""

from __future__ import annotations

from pathlib import Path

from epg.methods import find, metrics_folder, stage_named
from epg.methods.epg import STUDY_LABELS, STUDY_NETS
from epg.report.sample_efficiency import NETS, plot_study, study_points, study_table, twin_reach, write_study_csv
from pipeline.common import stage_parser
from pipeline.outputs import read_json


def full_store_folders() -> dict[str, str]:
    """{study net: the reports folder of its full-store point}: its row's GraspNet training."""
    return {tag: metrics_folder(stage_named(find(method).trained_by[0])) for tag, method, _ in STUDY_NETS}


def _load(path: Path) -> dict:
    return read_json(path, "run `dvc repro study_report` (the study reads each of its trainings' metrics and the "
                           "full store's)")


def study_markdown(reports: Path) -> str:
    """Write the study's figure and csv under ``reports/study/figures`` and return its README text."""
    metrics = {f"study/{net}_{n}": _load(reports / "study" / f"{net}_{n}" / "metrics.json")
               for n in STUDY_LABELS for net in NETS}
    full = {net: _load(reports / folder / "metrics.json") for net, folder in full_store_folders().items()}
    points = study_points(metrics, STUDY_LABELS, full)
    lines = ["# Sample efficiency: GraspNet against its training labels", ""]
    if not points:
        return "\n".join(lines + ["(no study points in this run)", ""])
    figures = reports / "study" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    write_study_csv(points, figures / "sample_efficiency.csv")
    plot_study(points, figures / "sample_efficiency.png")
    lines += [
        "Each net on a fixed random subset of the store's training labels (`train_grasp.train_labels`; the largest "
        "point is the full store), trained until its validation loss stopped falling (or its epoch cap), with the "
        "same validation scenes and closed-loop check (top-1 grasp on every object of held-out test-object scenes) "
        f"for all. Sizes: {', '.join(f'{n:,}' for n in STUDY_LABELS)} and the full store "
        "(`epg/methods/epg.py STUDY_LABELS`); the settings of each training are in its `settings.json`.", "",
        study_table(points), "", twin_reach(points), "", "![sample efficiency](figures/sample_efficiency.png)", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, reports="reports").parse_args(argv)
    reports = Path(args.reports)
    (reports / "study").mkdir(parents=True, exist_ok=True)
    (reports / "study" / "README.md").write_text(study_markdown(reports))
    print(f"[study_report] wrote {reports / 'study' / 'README.md'}")


if __name__ == "__main__":
    main()
