"""`dvc repro` with the whole run's wall time and each stage's, written beside the report.

    python -m epg.tools.time_repro                    # dvc repro, then reports/timing.{json,md}
    python -m epg.tools.time_repro -- train_push -f   # arguments after -- go to dvc repro
    python -m epg.tools.time_repro --from-log run.log # the table of a run whose output was saved to a file

A stage's time runs from DVC's "Running stage 'x'" line to the next stage line (or the end of the run), so it holds
everything the stage's command does: imports, checkpoint loads, training, its checks, its exit; DVC's hashing of
the stage's outputs is in it too. Skipped stages (unchanged) are listed with no time. The stages' own
``train_wall_s`` / ``wall_s`` metrics count their main loop only; this is what a user waits for. The files record
the commit (and whether the workspace had uncommitted changes), the profile, the machine's CPU and its core count,
so that a number is never read without where it came from.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from epg.tools.closure import ROOT

RUNNING = re.compile(r"Running stage '([^']+)'")
SKIPPED = re.compile(r"Stage '([^']+)' didn't change, skipping")


@dataclass
class StageClock:
    """Stage times from the lines of a `dvc repro` run; ``line(text, t)`` with ``t`` in seconds since the start."""

    stages: list[dict] = field(default_factory=list)
    _open: dict | None = None

    def line(self, text: str, t: float) -> None:
        if m := RUNNING.search(text):
            self._close(t)
            self._open = {"stage": m.group(1), "started_s": round(t, 1)}
            self.stages.append(self._open)
        elif m := SKIPPED.search(text):
            self._close(t)
            self.stages.append({"stage": m.group(1), "skipped": True})

    def finish(self, t: float) -> None:
        self._close(t)

    def _close(self, t: float) -> None:
        if self._open is not None:
            self._open["wall_s"] = round(t - self._open["started_s"], 1)
            self._open = None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git(*args: str) -> str:
    r = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
    return r.stdout.strip() if r.returncode == 0 else "?"


def _profile(params: Path) -> str:
    if not params.exists():
        return "?"
    m = re.search(r"^profile:\s*(\S+)", params.read_text(), re.M)
    return m.group(1) if m else "?"


def record(clock: StageClock, total_s: float, rc: int, command: list[str], started_utc: str) -> dict:
    ran = [s for s in clock.stages if "wall_s" in s]
    return {"command": " ".join(command), "started_utc": started_utc, "returncode": rc,
            "total_s": round(total_s, 1), "stages_run": len(ran),
            "stages_skipped": sum(1 for s in clock.stages if s.get("skipped")),
            "stage_s_sum": round(sum(s["wall_s"] for s in ran), 1),
            "commit": _git("rev-parse", "--short", "HEAD"), "uncommitted_changes": bool(_git("status", "--porcelain")),
            "profile": _profile(ROOT / "params.yaml"), "cpus": os.cpu_count(), "cpu": _cpu_model(),
            "stages": clock.stages}


def markdown(doc: dict) -> str:
    """The timing table: stages in the order they ran, each with its minutes and share of the run."""
    total = doc["total_s"] or 1.0
    lines = ["# Wall time of a `dvc repro` run", "",
             f"`{doc['command']}` started {doc['started_utc']} at commit {doc['commit']}"
             f"{' (with uncommitted changes)' if doc['uncommitted_changes'] else ''}, profile `{doc['profile']}`, "
             f"on {doc['cpus']} cores ({doc['cpu']}); exit code {doc['returncode']}.", "",
             f"**Whole run: {doc['total_s'] / 60:.1f} min** ({doc['stages_run']} stages run, "
             f"{doc['stages_skipped']} unchanged and skipped). A stage's time is from DVC starting it to the next "
             "stage: its command's whole process (imports, training, checks) and DVC's hashing of its outputs.", "",
             "| stage | min | share |", "|---|---|---|"]
    for s in doc["stages"]:
        if s.get("skipped"):
            lines.append(f"| {s['stage']} | skipped (unchanged) | |")
        elif "wall_s" in s:
            lines.append(f"| {s['stage']} | {s['wall_s'] / 60:.1f} | {100 * s['wall_s'] / total:.0f} % |")
    return "\n".join(lines) + "\n"


def write(doc: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(doc))


def from_log(path: Path) -> tuple[StageClock, float]:
    """Stage times from a saved log whose lines start with seconds since the run's start (``123s ...``), as
    ``--log`` writes them."""
    clock, last = StageClock(), 0.0
    for text in path.read_text().splitlines():
        m = re.match(r"\s*(\d+(?:\.\d+)?)s\s(.*)", text)
        if m:
            last = float(m.group(1))
            clock.line(m.group(2), last)
    clock.finish(last)
    return clock, last


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    ours, dvc_args = (argv[: argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "timing.json",
                    help="JSON record; the table goes beside it as .md (default reports/timing.json)")
    ap.add_argument("--log", type=Path, default=None, help="also write DVC's lines, each with its time, to this file")
    ap.add_argument("--from-log", type=Path, default=None, help="tabulate a log written by --log instead of running")
    args = ap.parse_args(ours)
    command = ["dvc", "repro", *dvc_args]
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    if args.from_log:
        if not args.from_log.exists():
            raise SystemExit(f"--from-log {args.from_log}: no such file")
        clock, total = from_log(args.from_log)
        write(record(clock, total, 0, ["(from log)", str(args.from_log)], "?"), args.out)
        return
    clock, t0 = StageClock(), time.monotonic()
    log = args.log.open("w") if args.log else None
    # DVC's own output goes through unchanged (its progress bars and the stages' output)
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    for text in proc.stdout:
        t = time.monotonic() - t0
        sys.stdout.write(text)
        clock.line(text, t)
        if log:
            log.write(f"{t:.1f}s {text}")
            log.flush()
    rc = proc.wait()
    total = time.monotonic() - t0
    clock.finish(total)
    if log:
        log.close()
    doc = record(clock, total, rc, command, started)
    write(doc, args.out)
    print(f"[time_repro] whole run {total / 60:.1f} min, {doc['stages_run']} stages run: {args.out.with_suffix('.md')}")
    if rc:
        raise SystemExit(rc)


if __name__ == "__main__":
    main()
