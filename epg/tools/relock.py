"""Record in dvc.lock a change that leaves every output as it was, when the outputs are not in this workspace.

    epg-relock                 # rewrite dvc.lock: each stage's cmd, code deps and params as now, outputs as recorded
    epg-relock --check         # exit 1 if dvc.lock is not current for the code and params (CI runs this)

`dvc commit` does this when the outputs are present; a fresh clone has only the small (uncached) reports, not the
data under data/. This tool keeps each stage's recorded outputs and recomputes what DVC compares before it would
rerun a stage: its command, the md5 of every file dep, its params' values. A dep that is another stage's output
takes that stage's recorded hash. Only use it after showing that the change cannot change outputs: run the smoke
pipeline before and after it and `epg-compare-runs check` the two (README, "Changing the code"). Stages renamed
since the lock was written are found by ``RENAMED``.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import re
from pathlib import Path

from epg.tools.closure import ROOT

RENAMED = ((r"^train_baseline@(\w+)$", r"train_baseline_\1"), (r"^evaluate_rows_(\w+?)@(\w+)$", r"evaluate_\1_\2"))


def _old_name(new: str, old_stages: dict) -> str | None:
    if new in old_stages:
        return new
    for old in old_stages:
        if any(re.sub(p, r, old) == new for p, r in RENAMED if re.match(p, old)):
            return old
    return None


def _file_entry(path: str) -> dict:
    data = (ROOT / path).read_bytes()
    return {"path": path, "hash": "md5", "md5": hashlib.md5(data).hexdigest(), "size": len(data)}


def _param(params: dict, key: str):
    node = params
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(f"params.yaml has no {key!r}")
        node = node[part]
    return copy.deepcopy(node)  # each stage its own copy: a shared object would be dumped as a YAML alias


def relock(lock_path: Path = ROOT / "dvc.lock", dvc_yaml: Path = ROOT / "dvc.yaml",
           params_path: Path = ROOT / "params.yaml") -> dict:
    from dvc.utils.serialize import load_yaml  # DVC's own YAML 1.2 reading (1e-05 is a number, as DVC sees it)

    old = load_yaml(str(lock_path))["stages"]
    pipeline = load_yaml(str(dvc_yaml))["stages"]
    params = load_yaml(str(params_path))
    outs = {o["path"]: o for s in old.values() for o in s.get("outs", [])}
    new: dict = {}
    for name, st in pipeline.items():
        before = _old_name(name, old)
        if before is None:
            raise SystemExit(f"[relock] stage {name!r} has no entry in {lock_path.name}: run it (`dvc repro {name}`)")
        deps = []
        for d in st.get("deps", []):
            if d in outs:
                deps.append({k: v for k, v in outs[d].items() if k != "persist"})
            elif (ROOT / d).is_file():
                deps.append(_file_entry(d))
            else:
                raise SystemExit(f"[relock] {name}: dep {d} is neither a file here nor a recorded output")
        entry = {"cmd": st["cmd"], "deps": sorted(deps, key=lambda d: d["path"])}
        if st.get("params"):
            if not all(isinstance(p, str) for p in st["params"]):
                raise SystemExit(f"[relock] {name}: only params of params.yaml by key are supported")
            entry["params"] = {"params.yaml": {k: _param(params, k) for k in sorted(st["params"])}}
        declared = {next(iter(o)) if isinstance(o, dict) else o
                    for key in ("outs", "metrics", "plots") for o in st.get(key, [])}
        recorded = {o["path"] for o in old[before].get("outs", [])}
        if declared != recorded:
            raise SystemExit(f"[relock] {name}: its outputs changed ({sorted(declared ^ recorded)}): run the stage")
        entry["outs"] = old[before]["outs"]
        new[name] = entry
    return {"schema": "2.0", "stages": new}


def stale_stages(lock_path: Path = ROOT / "dvc.lock", dvc_yaml: Path = ROOT / "dvc.yaml",
                 params_path: Path = ROOT / "params.yaml") -> dict[str, list[str]]:
    """{stage: what differs} for every stage whose command, code and data deps or params are not what ``dvc.lock``
    records: the stages `dvc repro` would rerun, found without the outputs (a fresh clone has none). Empty: the
    lock is current. A stage missing from the lock, or whose outputs changed, is reported too."""
    from dvc.utils.serialize import load_yaml

    old = load_yaml(str(lock_path))["stages"]
    try:
        new = relock(lock_path, dvc_yaml, params_path)["stages"]
    except SystemExit as e:  # a stage that never ran, or whose outputs changed
        return {"(lock)": [str(e)]}
    stale: dict[str, list[str]] = {}
    for name, entry in new.items():
        was = old[_old_name(name, old)]
        why = []
        if entry["cmd"] != was.get("cmd"):
            why.append("cmd")
        deps, deps_was = ({d["path"]: d.get("md5") for d in e.get("deps", [])} for e in (entry, was))
        why += [f"dep {d}" for d in sorted(set(deps) | set(deps_was)) if deps.get(d) != deps_was.get(d)]
        params, params_was = (e.get("params", {}).get("params.yaml", {}) for e in (entry, was))
        why += [f"param {k}" for k in sorted(set(params) | set(params_was)) if params.get(k) != params_was.get(k)]
        if why:
            stale[name] = why
    kept = {_old_name(name, old) for name in new}
    for name in old:
        if name not in kept:
            stale[name] = ["in dvc.lock but not in dvc.yaml"]
    return stale


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lock", default=str(ROOT / "dvc.lock"))
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a stage's command, deps or params differ from dvc.lock")
    args = ap.parse_args(argv)
    from dvc.utils.serialize import dump_yaml

    if args.check:
        stale = stale_stages(Path(args.lock))
        for name, why in stale.items():
            print(f"[relock] {name}: {', '.join(why[:6])}{' ...' if len(why) > 6 else ''}")
        if stale:
            raise SystemExit(f"[relock] {len(stale)} stage(s) differ from {args.lock}: rerun them (`dvc repro`), or, "
                             "for a change shown not to change outputs, `epg-relock` (README, \"Changing the code\")")
        print(f"[relock] {args.lock} is current")
        return
    lock = relock(Path(args.lock))
    dump_yaml(args.lock, lock)
    print(f"[relock] {args.lock}: {len(lock['stages'])} stages, outputs as recorded")


if __name__ == "__main__":
    main()
