"""Are two runs of the pipeline the same? Snapshot one run's data hashes and metrics, then check another against it.

    python -m epg.tools.compare_runs snapshot /tmp/pool.json       # after `dvc exp run -S profile=smoke`
    python -m epg.tools.compare_runs check /tmp/pool.json          # after the same with -S executor.kind=ray

What is compared: the DVC hash (dvc.lock) of every output under data/ (the grasp store, the checkpoints), every
metric of `dvc metrics show`, and the whole content of every evaluation results file and push-gain check
(``reports/**/results.json``, ``reports/**/push_gain.json`` that dvc.lock lists as outputs: every episode), each
without the values that measure
the run rather than its result (wall times, rates per second, worker counts, the executor, where a resumed
collection started). Exit status 1 and a list of the differences if they differ. ``check --executor ray`` also
fails unless those files say they ran on that executor. CI runs the smoke pipeline on the local pool and on Ray
and checks them with this.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import yaml

RUN_KEYS = {"workers", "resumed_at_scene", "executor"}  # besides wall times, keys in seconds ("_s") and rates ("per_s")


def is_run_measure(key: str) -> bool:
    return key in RUN_KEYS or "wall" in key or key.endswith("_s") or "per_s" in key


def data_hashes(lock: Path = Path("dvc.lock")) -> dict[str, str]:
    """{output path under data/: md5} of every stage in dvc.lock."""
    if not lock.exists():
        raise FileNotFoundError(f"{lock}: no dvc.lock here; run `dvc repro` (or `dvc exp run`) first")
    stages = (yaml.safe_load(lock.read_text()) or {}).get("stages", {})
    return {o["path"]: o.get("md5", "") for s in stages.values() for o in s.get("outs", [])
            if o["path"].startswith("data/")}


def flat_metrics(shown: dict) -> dict[str, float | int | bool | None]:
    """``dvc metrics show --json`` as {"file:key.key": value}, without the run measures."""
    out: dict = {}

    def walk(x, prefix: str) -> None:
        if isinstance(x, dict):
            for k, v in x.items():
                if not is_run_measure(str(k)):
                    walk(v, f"{prefix}{k}" if prefix.endswith(":") else f"{prefix}.{k}")
        else:
            out[prefix] = x

    for workspace in shown.values():
        for path, entry in (workspace.get("data") or {}).items():
            walk(entry.get("data", {}), f"{path}:")
    return out


RESULT_FILES = ("reports/**/results.json", "reports/**/push_gain.json")


def _without_run_measures(x):
    if isinstance(x, dict):
        return {k: _without_run_measures(v) for k, v in x.items() if not is_run_measure(str(k))}
    if isinstance(x, list):
        return [_without_run_measures(v) for v in x]
    return x


def _executors(x) -> set[str]:
    if isinstance(x, dict):
        return ({x["executor"]} if isinstance(x.get("executor"), str) else set()) | \
            set().union(*(_executors(v) for v in x.values()))
    return set()


def stage_outputs(lock: Path = Path("dvc.lock")) -> set[str]:
    """Every output path of dvc.lock's stages (files written by this run, not reports left from elsewhere)."""
    stages = (yaml.safe_load(lock.read_text()) or {}).get("stages", {}) if lock.exists() else {}
    return {o["path"] for s in stages.values() for o in s.get("outs", [])}


def result_files(root: Path = Path("."), only: set[str] | None = None) -> tuple[dict[str, str], dict[str, set[str]]]:
    """({file: sha256 of its content without run measures}, {file: executors it names}), of the files that are
    in ``only`` (relative paths; None: every one)."""
    digests, executors = {}, {}
    for pattern in RESULT_FILES:
        for f in sorted(root.glob(pattern)):
            if only is not None and f.relative_to(root).as_posix() not in only:
                continue
            doc = json.loads(f.read_text())
            text = json.dumps(_without_run_measures(doc), sort_keys=True)
            digests[f.as_posix()] = hashlib.sha256(text.encode()).hexdigest()[:16]
            executors[f.as_posix()] = _executors(doc)
    return digests, executors


def snapshot() -> dict:
    shown = json.loads(subprocess.run(["dvc", "metrics", "show", "--json"], check=True, capture_output=True,
                                      text=True).stdout or "{}")
    digests, executors = result_files(only=stage_outputs())
    return {"data": data_hashes(), "metrics": flat_metrics(shown), "results": digests,
            "executors": {k: sorted(v) for k, v in executors.items()}}


def differences(a: dict, b: dict) -> list[str]:
    diffs = []
    for part in ("data", "metrics", "results"):
        pa, pb = a.get(part, {}), b.get(part, {})
        for key in sorted(set(pa) | set(pb)):
            va, vb = pa.get(key, "<missing>"), pb.get(key, "<missing>")
            if va != vb:
                diffs.append(f"{part} {key}: {va} != {vb}")
    return diffs


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("snapshot", "check"))
    ap.add_argument("file", type=Path)
    ap.add_argument("--executor", choices=("pool", "ray"), help="check: the results must say they ran on it")
    args = ap.parse_args(argv)
    now = snapshot()
    if args.action == "snapshot":
        args.file.write_text(json.dumps(now, indent=1) + "\n")
        print(f"[compare_runs] {len(now['data'])} data outputs, {len(now['metrics'])} metrics and "
              f"{len(now['results'])} results files -> {args.file}")
        return
    if not args.file.exists():
        raise SystemExit(f"{args.file}: no snapshot; write one with `python -m epg.tools.compare_runs snapshot`")
    diffs = differences(json.loads(args.file.read_text()), now)
    if args.executor:
        diffs += [f"executor {k}: ran on {v or 'an unrecorded executor'}, expected {args.executor}"
                  for k, v in now["executors"].items() if v != [args.executor]]
    if diffs:
        print(f"[compare_runs] {len(diffs)} differences from {args.file}:\n  " + "\n  ".join(diffs))
        sys.exit(1)
    print(f"[compare_runs] same as {args.file}: {len(now['data'])} data outputs, {len(now['metrics'])} metrics, "
          f"{len(now['results'])} results files" + (f", all run on {args.executor}" if args.executor else ""))


if __name__ == "__main__":
    main()
