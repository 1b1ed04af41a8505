"""Settings compose: params.yaml is the default composition of pipeline/conf, an explicit -S beats the profile
(through the real `dvc exp run`), and each stage depends on exactly the keys it reads (through `dvc status`)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from epg.methods.epg import STUDY_LABELS
from epg.tools.compose import compose
from pipeline.params import load_params, model_settings, section

ROOT = Path(__file__).resolve().parents[1]
DVC = [sys.executable, "-m", "dvc"]


def test_committed_params_yaml_is_the_default_composition():
    committed = yaml.safe_load((ROOT / "params.yaml").read_text())
    assert committed == yaml.safe_load(compose([])), "params.yaml is stale: run `python -m epg.tools.compose`"


@pytest.mark.parametrize("profile", ["default", "smoke", "paper"])
def test_every_profile_builds_every_section(tmp_path, profile):
    """(c) each profile's composition passes every section's validation (and lists no unknown key)."""
    from epg.tools.settings_yaml import SECTIONS

    f = tmp_path / "params.yaml"
    f.write_text(compose([f"profile={profile}"]))
    p = load_params(f)
    assert p["profile"] == profile
    assert set(p) - {"_path", "profile"} == set(SECTIONS)
    built = {name: section(p, name, cls) for name, cls in SECTIONS.items()}
    assert {name: type(s) for name, s in built.items()} == SECTIONS
    sim = built["sim"]
    model = model_settings(p, sim.image_size)
    for name in ("train_grasp", "train_critic"):
        t = built[name]
        assert t.crop_px % model.spatial_divisor == 0 and sim.image_size % model.spatial_divisor == 0


def test_an_explicit_override_beats_the_profile_in_composition():
    p = yaml.safe_load(compose(["profile=paper", "train_grasp.epochs=3"]))
    assert p["train_grasp"]["epochs"] == 3 and p["collect"]["grasps_per_mask"] == 600 and p["profile"] == "paper"


def test_model_image_size_is_not_a_second_setting(tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text(yaml.safe_dump({"sim": {"image_size": 64}, "model": {"image_size": 128}}))
    with pytest.raises(ValueError, match="model.image_size is not a setting: the nets take sim.image_size"):
        model_settings(load_params(f), 64)
    f.write_text(yaml.safe_dump({"profile": "smoke", "profiles": {"smoke": {}}}))
    with pytest.raises(ValueError, match="epg.tools.compose"):
        load_params(f)


def _repo_copy(tmp_path: Path, dvc_yaml: str | None = None) -> Path:
    """A git + DVC repository holding this project's settings (and its dvc.yaml/dvc.lock, or ``dvc_yaml``)."""
    repo = tmp_path / "repo"
    shutil.copytree(ROOT / "pipeline" / "conf", repo / "pipeline" / "conf")
    (repo / ".dvc").mkdir()
    shutil.copy(ROOT / ".dvc" / "config", repo / ".dvc" / "config")
    shutil.copy(ROOT / "params.yaml", repo / "params.yaml")
    if dvc_yaml is None:
        shutil.copy(ROOT / "dvc.yaml", repo / "dvc.yaml")
        _lock_current_params(repo)
    else:
        (repo / "dvc.yaml").write_text(dvc_yaml)
    git = ["git", "-c", "user.name=epg-test", "-c", "user.email=test@epg.invalid"]
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run([*git, "add", "-A"], cwd=repo, check=True)
    subprocess.run([*git, "commit", "-qm", "settings"], cwd=repo, check=True)
    return repo


def _lock_current_params(repo: Path) -> None:
    """The committed dvc.lock with each stage's params set to today's params.yaml values, as after a run: so the
    test sees only what its own edit changes, whatever state the committed lock is in."""
    stages = {}
    for name, stage in yaml.safe_load((repo / "dvc.yaml").read_text())["stages"].items():
        if "foreach" in stage:  # name@key, each with the stage's params (ours interpolate none)
            stages.update({f"{name}@{k}": stage["do"] for k in stage["foreach"]})
        else:
            stages[name] = stage
    params = yaml.safe_load((repo / "params.yaml").read_text())
    lock = yaml.safe_load((ROOT / "dvc.lock").read_text())
    for name, stage in stages.items():
        values = {}
        for key in stage.get("params", []):
            v = params
            for part in key.split("."):
                v = v[part]
            values[key] = v
        lock["stages"].setdefault(name, {"cmd": stage["cmd"]})["params"] = {"params.yaml": values}
    (repo / "dvc.lock").write_text(yaml.safe_dump(lock, sort_keys=False))


def test_dvc_exp_run_applies_an_explicit_override_after_the_profile(tmp_path):
    stage = ("stages:\n  dump:\n    cmd: python -c \"import shutil; shutil.copy('params.yaml', 'seen.yaml')\"\n"
             "    params: [train_grasp, collect, push]\n    outs: [seen.yaml]\n")
    repo = _repo_copy(tmp_path, stage)
    r = subprocess.run([*DVC, "exp", "run", "-S", "profile=paper", "-S", "train_grasp.epochs=3", "-S", "push.max=3"],
                       cwd=repo, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    seen = yaml.safe_load((repo / "seen.yaml").read_text())
    assert seen["profile"] == "paper" and seen["train_grasp"]["epochs"] == 3
    assert seen["train_grasp"]["batch_size"] == 32 and seen["collect"]["grasps_per_mask"] == 600
    assert seen["push"]["max"] == 3 and seen["push"]["steps"] == 2000


GOAL_ROWS = {f"evaluate_goal_{m}" for m in ("xu2021", "wang2022", "wang_grasp_epg_push", "epg_grasp_wang_push",
                                           "epg_non_equi")}
CLEARING = {"evaluate_clearing", "evaluate_clearing_xu2021", "evaluate_clearing_wang2022"}
CONSTRAINED = {"evaluate_constrained", "evaluate_constrained_xu2021", "evaluate_constrained_wang2022"}
GENERALISATION = {"evaluate_goal_household", "evaluate_goal_everyday", "evaluate_layouts"}  # EPG on unseen objects
EVALUATE = {"evaluate_goal"} | GOAL_ROWS | CLEARING | CONSTRAINED | GENERALISATION
BASELINES = {"train_baseline_xu2021", "train_baseline_wang2022"}
TWINS = {"train_grasp_twin", "train_critic_twin", "train_push_twin"}
BANDITS = {"train_push", "train_push_twin", "train_push_wang_grasp"}
STUDY = {f"study_grasp_{net}_{n}" for net in ("c6", "twin") for n in STUDY_LABELS}  # GraspNet's sample-efficiency


def _param_changes(repo: Path) -> dict:
    r = subprocess.run([*DVC, "status", "--json"], cwd=repo, capture_output=True, text=True, check=True)
    out = {}
    for stage, changes in json.loads(r.stdout or "{}").items():
        for c in changes:
            if isinstance(c, dict) and "changed deps" in c:
                out[stage] = c["changed deps"].get("params.yaml", {})
    return out


KEY_RERUNS = [(("train_critic", "lr"), {"train_critic", "train_critic_twin"}),
              (("train_grasp", "epochs"), {"train_grasp", "train_grasp_twin"} | STUDY),
              (("model", "equivariant"), {"train_grasp", "train_critic"} | TWINS
               | BANDITS | STUDY),
              (("sim", "image_size"), {"collect", "train_grasp", "train_critic"} | TWINS
               | BANDITS | BASELINES | EVALUATE | STUDY | {"objects", "layouts"}),
              (("push", "max"), BANDITS | EVALUATE),
              # tau: the chance the EPG bandits' calibration aims at, and the rule's (evaluation)
              (("push", "tau"), EVALUATE | {"train_push", "train_push_twin"}),
              (("push", "calibration_targets"), {"train_push", "train_push_twin"}),
              (("push", "twin_rotations"), BANDITS),
              (("push", "twin_batch_size"), BANDITS),
              # later stages read the crop from CriticNet's checkpoint
              (("train_critic", "crop_px"), {"train_critic", "train_critic_twin"}),
              (("evaluate", "constrained_iterations"), CONSTRAINED),
              (("evaluate", "clearing_max_failures"), CLEARING),
              (("evaluate", "everyday_per_kind"), {"objects"}),
              (("evaluate", "layouts_per_kind"), {"layouts"}),
              (("baselines", "steps"), BASELINES),
              (("baselines", "mixed_push_steps"), {"train_push_wang_grasp"}),
              # the rows that grasp with a baseline's Q read its threshold from the
              # checkpoint (calibrated by the training, which reads this key)
              (("baselines", "grasp_q_threshold"), BASELINES),
              (("baselines", "calibration_success"), BASELINES),
              (("evaluate", "workers"), set()),
              (("collect", "workers"), set()),  # the store does not depend on it
              (("collect", "n_scenes"), {"collect"})]


@pytest.fixture(scope="module")
def key_changes(tmp_path_factory):
    """The params each stage sees changed by `dvc status`, before and after one edit of every key of KEY_RERUNS at
    once, with the size renamed and a section no stage reads added: one repository copy and two `dvc` runs for all
    keys (a `dvc status` per key took 4-5 s each). DVC names each changed key a stage tracks (``push.max``), or the
    section where a stage tracks a whole one (``sim``), so every key's stages can be read off one status."""
    repo = _repo_copy(tmp_path_factory.mktemp("keys"))
    before = _param_changes(repo)
    params = yaml.safe_load((repo / "params.yaml").read_text())
    for (sec, name), _ in KEY_RERUNS:
        value = params[sec][name]
        params[sec][name] = (not value) if isinstance(value, bool) else value * 2 + 1
    # neither the name of the size nor a section no stage reads may rerun anything by itself
    params["profile"] = "renamed"
    params["not_a_section"] = {"rounds": 7}
    (repo / "params.yaml").write_text(yaml.safe_dump(params))
    return before, _param_changes(repo)


def _reads(changes: dict, key: tuple[str, str]) -> bool:
    return ".".join(key) in changes or key[0] in changes


def test_neither_the_size_name_nor_an_unread_section_reruns_anything(key_changes):
    before, after = key_changes
    assert after and not any(k.split(".")[0] in ("profile", "not_a_section") for ch in after.values() for k in ch)
    # every key DVC reports changed is one of the edited keys (or its section): nothing else moved
    edited = {".".join(k) for k, _ in KEY_RERUNS} | {k[0] for k, _ in KEY_RERUNS}
    assert {k for s, ch in after.items() for k in ch if k not in before.get(s, {})} <= edited


@pytest.mark.parametrize("key, reruns", KEY_RERUNS)
def test_a_stage_depends_only_on_the_keys_it_reads(key_changes, key, reruns):
    before, after = key_changes
    changed = {s for s, ch in after.items() if _reads(ch, key) and not _reads(before.get(s, {}), key)}
    assert changed == reruns, {s: after.get(s) for s in changed ^ reruns}


def _plain(value):
    """YAML's view of a settings value: tuples as lists."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return [_plain(v) for v in value] if isinstance(value, (list, tuple)) else value


@pytest.mark.parametrize("name", ["sim", "collect", "model", "train_grasp", "train_critic", "push", "baselines",
                                  "executor", "evaluate"])
def test_every_default_params_value_is_its_dataclass_default(name):
    """(a) one source per setting: the committed default params.yaml holds the dataclass defaults, value by value."""
    import dataclasses

    from epg.tools.settings_yaml import NOT_PARAMS, SECTIONS

    committed = yaml.safe_load((ROOT / "params.yaml").read_text())
    defaults = _plain(dataclasses.asdict(SECTIONS[name]()))
    for key in NOT_PARAMS.get(name, {}):
        defaults.pop(key)
    differences = {k: (committed[name].get(k, "<missing>"), defaults.get(k, "<missing>"))
                   for k in set(committed[name]) | set(defaults)
                   if committed[name].get(k, "<missing>") != defaults.get(k, "<missing>")}
    assert not differences, f"{name}: params.yaml value vs {SECTIONS[name].__name__} default: {differences}"


def test_params_hold_exactly_the_sections_and_the_profile():
    from epg.tools.settings_yaml import SECTIONS, default_params

    committed = yaml.safe_load((ROOT / "params.yaml").read_text())
    assert committed == {**default_params(), "profile": "default"}
    assert list(committed) == [*SECTIONS, "profile"]


def test_the_train_sections_have_their_own_defaults():
    from epg.train.settings import CriticTrainSettings, GraspTrainSettings, TrainSettings

    g, c = GraspTrainSettings(), CriticTrainSettings()
    assert isinstance(g, TrainSettings) and isinstance(c, TrainSettings)
    assert (c.crop_px, c.batch_size, c.closed_loop_scenes) == (48, 16, 0) and (g.crop_px, g.batch_size) == (64, 8)


def test_committed_config_yaml_is_generated_from_the_dataclasses():
    """(b) pipeline/conf/config.yaml is exactly what the dataclasses generate (defaults and comments)."""
    from epg.tools.settings_yaml import config_yaml

    committed = (ROOT / "pipeline" / "conf" / "config.yaml").read_text()
    assert committed == config_yaml(), "pipeline/conf/config.yaml is stale: run `epg-pipeline-yaml`"


def test_config_yaml_carries_the_field_comments():
    from epg.tools.settings_yaml import config_yaml

    lines = config_yaml().splitlines()
    assert "  steps: 600               # bandit steps (paper: 2000)" in lines
    assert any(line.startswith("push:") and "# step 2 (train_push)" in line for line in lines)
    assert "  timestep_s: 0.004166666666666667  # 1/240 s" in lines
    assert "  critic_lr: 1.0e-05       # CriticNet fine-tuning" in lines  # a float YAML 1.1 reads back as one
    assert max(len(line) for line in lines) <= 120


@pytest.mark.parametrize("profile", ["default", "smoke", "paper"])
def test_a_profile_lists_only_what_differs_from_the_defaults(profile):
    """(d) no profile repeats a default: a default changes in one place, its dataclass."""
    from epg.tools.settings_yaml import default_params

    listed = yaml.safe_load((ROOT / "pipeline" / "conf" / "profile" / f"{profile}.yaml").read_text())
    assert listed.pop("profile") == profile
    defaults = default_params()
    same = [f"{name}.{key}" for name, keys in listed.items() for key, value in keys.items()
            if _plain(value) == defaults[name][key]]
    assert not same, f"profile/{profile}.yaml repeats defaults: {same}"


def test_a_plain_dash_s_can_set_a_code_default():
    assert yaml.safe_load(compose(["train_grasp.threads=8"]))["train_grasp"]["threads"] == 8


def test_every_section_is_read_with_its_own_class():
    """``section(params, "train_critic", X)``: X must be the section's class (SECTIONS), so that a read falls back
    on no other section's defaults."""
    import ast

    from epg.tools.settings_yaml import SECTIONS

    wrong = []
    for path in sorted([*(ROOT / "pipeline").rglob("*.py"), *(ROOT / "epg").rglob("*.py")]):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "section" and len(node.args) == 3
                    and isinstance(node.args[1], ast.Constant) and isinstance(node.args[2], ast.Name)):
                name, cls = node.args[1].value, node.args[2].id
                if cls != SECTIONS[name].__name__:
                    wrong.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name} read as {cls}, not "
                                 f"{SECTIONS[name].__name__}")
    assert not wrong, wrong
