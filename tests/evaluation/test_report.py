"""The generated report's tables: the paper's numbers beside ours, intervals, counts."""

import json
from dataclasses import replace

import pytest

from epg.evaluation.results import summarize
from epg.methods import all_rows
from epg.report.evaluation import push_gain_chart, table_one, table_three, table_two


def _goal(config, key, successes, pushes):
    return {"config": config, "key": key, "seed": 0, "round": 0,
            "episodes": [{"object": i + 1, "success": bool(s), "lost": False, "grasps": 1, "pushes": p,
                          "actions": p + 1} for i, (s, p) in enumerate(zip(successes, pushes, strict=True))]}


def test_table_one_lays_out_the_papers_rows_and_ours_with_intervals():
    goal = {"summary": summarize("goal", [_goal("epg", 10, [1, 1, 0, 1], [0, 2, 5, 1]),
                                          _goal("epg_no_push", 10, [1, 0, 0, 1], [0, 0, 0, 0])])}
    text = table_one(goal, [10, 15])
    assert "| paper: Ours (EPG) | 97.0 | 77.6 | 95.1 | 69.0 |" in text
    # ours: 3/4 = 75.0 % with its Wilson interval; ME = 4 grasps / 12 actions; no 15-object data: dashes
    assert "| **ours: EPG (exact masks)** | 75.0 [30, 95] | 33.3 | - | - |" in text
    assert "| ours: EPG, no push | 50.0 [15, 85] | 100.0 | - | - |" in text


def test_table_two_shows_without_and_with_pushes():
    # GSR = successes / grasps and DR = removed / objects differ here (a swap of the two shows), and the object
    # pushed off the table stays in DR's denominator
    rows = [{"config": c, "key": 10, "objects": 10, "removed": r, "grasps": g, "successes": r, "pushes": p,
             "fallen": f, "actions": g + p, "end": "cleared"} for c, r, g, p, f in (("epg_no_push", 6, 8, 0, 0),
                                                                                     ("epg", 9, 11, 4, 1))]
    text = table_two({"summary": summarize("clearing", rows)}, [10])
    assert "| paper: Ours (EPG) | 83.0 / 97.5 | 69.2 / 93.9 |" in text
    ours = next(line for line in text.splitlines() if line.startswith("| **ours: EPG"))
    # GSR without / with: 6/8, 9/11; DR without / with: 6/10, 9/10
    assert ours.split(" | ")[1:] == ["75.0 [41, 93] / 81.8 [52, 95]", "60.0 [31, 83] / 90.0 [60, 98] |"]


def test_table_three_counts_iterations_per_case(tmp_path):
    rows = [{"config": "epg", "key": c, "success": s, "pushes": 1, "lost": False} for c, s in
            ((1, True), (1, False), (2, True))]
    text = table_three({"summary": summarize("constrained", rows)}, [1, 2])
    assert "| paper (real robot): Ours (EPG) | 10/10 | 10/10 | 20/20 |" in text
    assert "| **ours: EPG (exact masks)** (simulated) | 1/2 | 1/1 | 2/3 |" in text
    push_gain_chart({"EPG": {"10": {"gain": 0.1, "ci95": [-0.05, 0.25]}, "25": {"gain": 0.2, "ci95": [0.05, 0.3]}},
                     "Wang": {"10": {"gain": 0.0, "ci95": [-0.1, 0.1]}}}, tmp_path / "gain.png")
    assert (tmp_path / "gain.png").stat().st_size > 1000


def test_every_row_of_the_papers_tables_gets_our_numbers_in_the_papers_order():
    configs = ["epg", "epg_no_push", "xu2021", "xu2021_no_push", "wang2022", "wang2022_no_push",
               "wang_grasp_epg_push", "epg_grasp_wang_push", "epg_non_equi"]
    goal = {"summary": summarize("goal", [_goal(c, 10, [1, 0], [1, 0]) for c in configs])}
    from pipeline.report import _merged

    merged = _merged({"goal": {"summary": {k: v for k, v in goal["summary"].items() if k.startswith("epg")}}},
                     {"rows": {"goal": {"summary": {k: v for k, v in goal["summary"].items()
                                                    if not k.startswith("epg")}}}}, "goal")
    text = table_one(merged, [10])
    ours = [line.split(" | ")[0] for line in text.splitlines() if line.startswith("| ours") or line.startswith("| **")]
    assert ours == ["| ours: Xu et al. 2021", "| ours: Wang et al. 2022", "| ours: Wang (grasp) + EPG (push)",
                    "| ours: Wang (push) + EPG (grasp)", "| ours: EPG, non-equivariant twins + rotation augmentation",
                    "| **ours: EPG (exact masks)**", "| ours: EPG, no push", "| ours: Xu et al. 2021, no push",
                    "| ours: Wang et al. 2022, no push"]
    rows = [{"config": c, "key": 10, "objects": 10, "removed": 5, "grasps": 6, "successes": 5, "pushes": 1,
             "fallen": 0, "actions": 7, "end": "cleared"} for c in ("xu2021", "xu2021_no_push", "epg", "epg_no_push")]
    two = table_two({"summary": summarize("clearing", rows)}, [10])
    assert "| ours: Xu et al. 2021 | 83.3 [44, 97] / 83.3 [44, 97] |" in two
    assert two.index("ours: Xu et al. 2021") < two.index("ours: EPG")


def test_a_row_that_failed_its_learning_gate_is_shown_as_failed_with_its_numbers():
    from epg.report.training_notes import gate_note as _gate_note
    from pipeline.report import failed_rows

    registry = all_rows()
    gate = {"gate_targets": 100, "gate_greedy_success": 0.3, "gate_greedy_ci": [0.22, 0.4],
            "gate_random_success": 0.27, "gate_random_ci": [0.19, 0.37], "gate_passed": False, "threshold": 0.8,
            "threshold_calibrated": False}
    metrics = {"baselines/wang2022": gate, "baselines/xu2021": {**gate, "gate_passed": True}}
    # Wang's grasp net failed: its own row and the row that grasps with it, not the one that only pushes with it
    assert failed_rows(registry, metrics) == {"wang2022", "wang_grasp_epg_push"}
    goal = {"summary": summarize("goal", [_goal(c, 10, [1, 0], [1, 0]) for c in
                                          ("xu2021", "wang2022", "wang2022_no_push", "epg_grasp_wang_push")])}
    text = table_one(goal, [10], registry, frozenset(failed_rows(registry, metrics)))
    assert "| ours: Wang et al. 2022 (**failed to train**: learning gate) | 50.0 [9, 91] |" in text
    assert "| ours: Wang et al. 2022, no push (**failed to train**: learning gate) |" in text
    assert "| ours: Xu et al. 2021 | 50.0" in text and "| ours: Wang (push) + EPG (grasp) | 50.0" in text
    rows = [{"config": c, "key": 10, "objects": 10, "removed": 5, "grasps": 6, "successes": 5, "pushes": 1,
             "fallen": 0, "actions": 7, "end": "cleared"} for c in ("wang2022", "xu2021")]
    two = table_two({"summary": summarize("clearing", rows)}, [10], registry, frozenset({"wang2022"}))
    assert "| ours: Wang et al. 2022 (**failed to train**: learning gate) |" in two
    assert "| ours: Xu et al. 2021 |" in two
    note = _gate_note(gate)
    assert "30 % [22, 40] vs random grasps on the goal's mask 27 % [19, 37]" in note and "FAILED" in note
    assert "passed" in _gate_note({**gate, "gate_passed": True}) and "not run" in _gate_note({})


def test_the_report_says_how_each_step1_net_ended_its_training():
    from epg.report.training_notes import budget as _budget

    base = {"epoch_kept": 5, "steps_kept": 600, "steps_done": 960, "epochs_done": 8, "epochs_cap": 20,
            "train_wall_s": 180.0}
    assert _budget({**base, "stopped_early": True, "patience": 3}) == (
        "kept epoch 5 (600 of 960 steps), stopped early after 8 of at most 20 epochs, 3.0 min of training")
    full = {**base, "epochs_done": 20, "steps_done": 2400, "epoch_kept": 19, "stopped_early": False, "patience": 3}
    assert "ran the whole cap of 20 epochs (validation still improving within the last 3)" in _budget(full)
    assert "ran all 8 epochs (no early stopping)" in _budget({**base, "stopped_early": False, "patience": 0})
    assert _budget({}) == "budget not recorded"


def test_the_sample_efficiency_study_table_and_its_answer():
    from epg.report.sample_efficiency import study_points, study_table, twin_reach

    def m(labels, auc, gsr, n=120, epoch=4):
        return {"train_labels": labels, "val_auc": auc, "gsr": gsr, "grasps": n, "successes": round(gsr * n),
                "epoch_kept": epoch}

    metrics = {"study/c6_1000": m(1000, 0.80, 0.70), "study/twin_1000": m(1000, 0.70, 0.50),
               "study/c6_3000": m(3000, 0.85, 0.80), "study/twin_3000": m(3000, 0.75, 0.60),
               "study/c6_30000": m(64000, 0.93, 0.90), "study/twin_30000": m(64000, 0.80, 0.70)}  # a small store
    full = {"c6": m(64000, 0.93, 0.90), "twin": m(64000, 0.80, 0.70)}
    points = study_points(metrics, (1000, 3000, 10000, 30000), full)
    assert [p["labels"] for p in points] == [1000, 3000, 64000]  # 10k missing; 30k = the full store: one point
    table = study_table(points)
    assert "| 1,000 | 0.800 | 70.0 [" in table and "of 120 |" in table
    assert "does not reach" in twin_reach(points) and "70.0 %" in twin_reach(points)
    full["twin"] = m(64000, 0.95, 0.92)
    metrics["study/twin_30000"] = full["twin"]
    assert "at 64,000 training labels" in twin_reach(study_points(metrics, (1000, 3000, 30000), full))


def test_the_study_page_reads_every_training_it_names_and_draws_the_curve(tmp_path):
    from epg.methods.epg import STUDY_LABELS
    from pipeline.study_report import study_markdown

    def write(folder, labels, auc, gsr):
        (tmp_path / folder).mkdir(parents=True, exist_ok=True)
        (tmp_path / folder / "metrics.json").write_text(json.dumps(
            {"train_labels": labels, "val_auc": auc, "gsr": gsr, "grasps": 100, "successes": round(100 * gsr),
             "epoch_kept": 3}))

    write("train_grasp", 64000, 0.94, 0.90)
    write("twins/train_grasp", 64000, 0.92, 0.80)
    with pytest.raises(FileNotFoundError, match=f"study/c6_{STUDY_LABELS[0]}/metrics.json"):
        study_markdown(tmp_path)
    for n in STUDY_LABELS:
        write(f"study/c6_{n}", n, 0.85, 0.80)
        write(f"study/twin_{n}", n, 0.75, 0.60)
    text = study_markdown(tmp_path)
    assert f"| {STUDY_LABELS[0]:,} | 0.850 | 80.0 [" in text and "| 64,000 | 0.940 | 90.0 [" in text
    assert "does not reach" in text
    assert (tmp_path / "study" / "figures" / "sample_efficiency.png").stat().st_size > 0
    rows = (tmp_path / "study" / "figures" / "sample_efficiency.csv").read_text().splitlines()
    assert len(rows) == 1 + len(STUDY_LABELS) + 1


def test_the_report_tables_each_pushnets_check_against_random_pushes():
    """train_push's push-gain check, from the stages' metrics: freed targets with Wilson intervals for PushNet and
    random pushes, the targets only one of them freed, and the sign test; a net whose check did not run says so."""
    from epg.report.evaluation import pushnet_check_table

    epg = {"eval_targets": 40, "eval_successes_pushnet": 32, "eval_successes_random": 27, "eval_successes_none": 0,
           "eval_pushnet_only": 8, "eval_random_only": 3, "eval_sign_test_p": 0.2265625, "steps": 900}
    twin = {**epg, "eval_successes_pushnet": 21, "eval_successes_random": 30, "eval_pushnet_only": 4,
            "eval_random_only": 13, "eval_sign_test_p": 0.049041748046875}
    no_push = {"eval_targets": 40, "eval_successes_none": 0, "eval_success_none": 0.0, "steps": 0}  # push.max=0
    text = pushnet_check_table({"EPG (C6)": epg, "twin": twin, "other": {"steps": 900}, "never": no_push})
    lines = text.splitlines()
    assert lines[2].startswith("| EPG (C6) | 900 | 40 | 32 (80.0 % [65.2, 89.5]) | 27 (67.5 % [52.0, 79.9]) | 8 | 3 |")
    assert "| 0.227 | level |" in lines[2]  # more freed, but not by more than chance: not called ahead
    assert "| twin | 900 | 40 | 21 (52.5 % " in lines[3] and "| 0.049 | behind |" in lines[3]
    assert lines[4] == "| other | 900 | - | - | - | - | - | - | not run |"
    assert lines[5] == "| never | 0 | - | - | - | - | - | - | not run |"  # push.max=0: no pusher was checked


def _episode(pushnet: int | None, random: int | None, limit: int = 5) -> dict:
    """A push-gain record: each pusher freed its target after that many pushes (None: not within push.max)."""
    def arm(k):
        return {"success": k is not None, "pushes": [(0.0, 0.0, 0.0)] * (limit if k is None else k)}
    return {"scene": 0, "object": 1, "before": 0.3, "pushnet": arm(pushnet), "random": arm(random)}


def test_the_push_budget_table_counts_targets_freed_within_k_pushes_paired_from_the_checks_episodes(tmp_path):
    """The bandit learns the reward of one push, and five random pushes free most targets (the five-push check
    saturates): the report also counts, from push_gain.json's episodes, the targets each pusher freed within its
    first k pushes for every k, paired on the same targets with the sign test, Holm-adjusted over the budgets."""
    from epg.report.push_budget import budget_counts, budget_curves, push_budget_chart, push_budget_table

    # 10 freed by PushNet's first push and by random's third; 1 freed by random's first and PushNet's second; 3 by
    # both at once; 6 by neither within five
    episodes = [_episode(1, 3)] * 10 + [_episode(2, 1)] + [_episode(1, 1)] * 3 + [_episode(None, None)] * 6
    gain = {"targets": 20, "episodes": episodes}
    first = budget_counts(gain, 1)
    assert (first["pushnet"], first["random"], first["pushnet_only"], first["random_only"]) == (13, 4, 10, 1)
    assert first["sign_test_p"] == pytest.approx(2 * (1 + 11) / 2**11)  # 1 of 11 discordant pairs
    assert (first["pushes_pushnet"], first["pushes_random"]) == (20, 20)  # one each
    second = budget_counts(gain, 2)
    assert (second["pushnet"], second["random"], second["pushnet_only"], second["random_only"]) == (14, 4, 10, 0)
    third = budget_counts(gain, 3)  # random's third pushes catch up: level
    assert (third["pushnet"], third["random"], third["pushnet_only"], third["random_only"]) == (14, 14, 0, 0)
    assert (third["pushes_pushnet"], third["pushes_random"]) == (10 + 2 + 3 + 18, 30 + 1 + 3 + 18)
    curves = budget_curves(gain, 5)
    assert [c["budget"] for c in curves] == [1, 2, 3, 4, 5]
    raw = [c["sign_test_p"] for c in curves]
    assert raw[2:] == [1.0, 1.0, 1.0] and curves[4]["pushnet"] == 14
    # Holm over the five budgets: the smallest p times 5, the next times 4 (and never below the one before)
    assert curves[1]["holm_p"] == pytest.approx(5 * raw[1])
    assert curves[0]["holm_p"] == pytest.approx(max(5 * raw[1], 4 * raw[0]))
    lines = push_budget_table({"twin": (gain, 5), "none": ({"targets": 0}, 5), "never": (gain, 0)}).splitlines()
    assert len(lines) == 2 + 5 + 2
    assert lines[2].startswith("| twin | 1 | 20 | 13 (65.0 % [")
    assert lines[2].endswith(f"| 10 | 1 | 0.0117 | {curves[0]['holm_p']:.3g} | 20 / 20 | ahead |")
    assert lines[3].endswith(f"| 10 | 0 | {raw[1]:.3g} | {curves[1]['holm_p']:.3g} | 27 / 36 | ahead |")
    assert lines[4].endswith("| 0 | 0 | 1 | 1 | 33 / 52 | level |")
    assert lines[7] == "| none | - | - | - | - | - | - | - | - | - | not run |"
    assert lines[8] == "| never | - | - | - | - | - | - | - | - | - | not run |"  # push.max = 0
    # the verdict reads the adjusted p: 6 of 6 discordant pairs at the first push is p = 0.031 raw, 0.0625 over
    # two budgets, so not "ahead"
    many = {"targets": 10, "episodes": [_episode(1, None, 2)] * 6 + [_episode(None, None, 2)] * 4}
    row = push_budget_table({"close": (many, 2)}).splitlines()[2]
    assert f"| 6 | 0 | {2 / 2**6:.3g} | {2 * 2 / 2**6:.3g} |" in row and row.endswith("| level |")
    once = {"targets": 10, "episodes": [_episode(1, None, 1)] * 6 + [_episode(None, None, 1)] * 4}
    assert push_budget_table({"close": (once, 1)}).splitlines()[2].endswith("| ahead |")  # one budget: raw p
    # budgets past the check's own limit would repeat its last row: refused
    with pytest.raises(ValueError, match="push.max = 3"):
        budget_curves(gain, 3)
    assert push_budget_chart({"twin": (gain, 5), "none": ({"targets": 0}, 5)}, tmp_path / "budget.png")
    assert (tmp_path / "budget.png").stat().st_size > 1000
    assert not push_budget_chart({"none": ({"targets": 0}, 5)}, tmp_path / "nothing.png")
    assert not (tmp_path / "nothing.png").exists()


def test_a_new_row_reaches_every_part_of_the_report_from_its_registry_entry(monkeypatch, tmp_path):
    """A row of the user's, one ``Row`` and its training ``Stage``: the report's training notes, learning gate,
    PushNet check table and pictures pick it up with no edit of the report's code."""
    from epg.methods import baselines as family
    from epg.methods import find
    from epg.methods.spec import Stage
    from epg.report.push_budget import push_budget_table
    from pipeline import report

    stage = Stage("train_my_method", "pipeline.train_baseline", (), ("baselines",),
                  reports=("reports/mine/push_gain.json",), metrics=("reports/mine/metrics.json",))
    mine = replace(find("xu2021"), name="my_method", label="My method", order=15, trained_by=(stage.name,),
                   push_check="my PushNet", pictures=1)
    monkeypatch.setitem(family.ROWS, "my_method", mine)
    monkeypatch.setattr(family, "STAGES", [*family.STAGES, stage])
    registry = all_rows()
    assert report._training_stages()["mine"] == "train_my_method"
    metrics = {"mine": {"actions": 12, "grasps": 7, "pushes": 5, "train_wall_s": 60.0, "gate_passed": False,
                        "gate_targets": 10, "gate_greedy_success": 0.2, "gate_greedy_ci": [0.05, 0.5],
                        "gate_random_success": 0.2, "gate_random_ci": [0.05, 0.5], "threshold": 0.5,
                        "eval_targets": 4}}
    notes = report._training_notes(registry, metrics)
    assert "- My method: 12 simulated actions (7 grasps, 5 pushes) in 1.0 min" in notes
    assert notes.index("Xu et al. 2021") < notes.index("My method") < notes.index("Wang et al. 2022")
    assert "my_method" in report.failed_rows(registry, metrics)
    assert report._push_checks(registry, metrics)["my PushNet"]["eval_targets"] == 4
    assert report._push_budgets(registry, tmp_path)["my PushNet"] == ({}, 0)  # its stage has not run: "not run"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "push_gain.json").write_text(json.dumps({"targets": 1, "episodes": [_episode(1, None)]}))
    with pytest.raises(FileNotFoundError, match="settings.json"):  # the check's push.max comes from its settings
        report._push_budgets(registry, tmp_path)
    (tmp_path / "mine" / "settings.json").write_text(json.dumps({"push": {"max": 5}}))
    assert report._push_budgets(registry, tmp_path)["my PushNet"][1] == 5
    budgets = push_budget_table(report._push_budgets(registry, tmp_path)).splitlines()
    assert any(line.startswith("| my PushNet | 1 | 1 | 1 (100.0 % [") for line in budgets)
    pics = tmp_path / "evaluate" / "my_method" / "goal" / "pictures"
    pics.mkdir(parents=True)
    (pics / "my_method_1.png").write_bytes(b"")
    shown = report._other_pictures(registry, tmp_path)
    assert shown[0] == "Goal-conditioned, Xu et al. 2021, My method and Wang et al. 2022:"
    assert "![my_method_1](evaluate/my_method/goal/pictures/my_method_1.png)" in shown


def test_the_study_pages_nets_are_the_registrys_study_nets():
    from epg.methods.epg import STUDY_NETS
    from epg.report.sample_efficiency import NETS

    assert NETS == tuple(tag for tag, _, _ in STUDY_NETS)
