"""`dvc repro` with the whole run's wall time and each stage's, written beside the report.

    python -m epg.tools.time_repro                    # dvc repro, then reports/timing.{json,md}
    python -m epg.tools.time_repro -- train_push -f   # arguments after -- go to dvc repro
    python -m epg.tools.time_repro --from-log run.log # the table of a run whose output was saved to a file

A stage's time runs from DVC's "Running stage 'x'" line to its lock update (or the next stage line, or the end of
the run), so it holds everything the stage's command does: imports, checkpoint loads, training, its checks, its
exit; DVC's hashing of the stage's outputs is in it too. Skipped and run-cache stages are listed with no time.
The stages' own ``train_wall_s`` / ``wall_s`` metrics count their main loop only; this is what a user waits for.
The files record the commit (and whether code or settings differed from it), the profile, the machine's CPU and
its core count, so that a number is never read without where it came from.
"""

from __future__ import annotations

import argparse
import io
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

# DVC 3's lines (dvc/repo/reproduce.py, dvc/stage/cache.py, dvc/dvcfile.py), matched on the whole stripped line
RUNNING = re.compile(r"^Running stage '([^']+)':$")
SKIPPED = re.compile(r"^Stage '([^']+)' didn't change, skipping$")
CACHED = re.compile(r"^Stage '([^']+)' is cached - skipping run, checking out outputs$")
LOCKED = re.compile(r"^Updating lock file '[^']+'$")


@dataclass
class StageClock:
    """Stage times from the lines of a `dvc repro` run; ``line(text, t)`` with ``t`` in seconds since the start.

    A stage runs from its "Running stage" line to its lock update (or, failing one, the next stage line or the
    end); what DVC does between stages (checking the next stage's deps, the run cache, checking out cached
    outputs) is the run's total minus the stages' sum."""

    stages: list[dict] = field(default_factory=list)
    _open: dict | None = None

    def line(self, text: str, t: float) -> None:
        text = text.strip()
        if m := RUNNING.match(text):
            self._close(t)
            self._open = {"stage": m.group(1), "started_s": round(t, 1)}
            self.stages.append(self._open)
        elif LOCKED.match(text):
            self._close(t)
        elif m := SKIPPED.match(text):
            self._close(t)
            self.stages.append({"stage": m.group(1), "skipped": True})
        elif m := CACHED.match(text):
            self._close(t)
            self.stages.append({"stage": m.group(1), "cached": True})

    def finish(self, t: float, failed: bool = False) -> None:
        """Close the stage still open at the end; ``failed``: the run's exit was not 0, so that stage failed."""
        if failed and self._open is not None:
            self._open["failed"] = True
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


def provenance() -> dict:
    """Where a run's numbers come from, read before it starts: the commit as the report states it (marked when code
    or settings differ from it; ``pipeline.report``), the profile of ``params.yaml``, the CPU and its cores."""
    from pipeline.params import load_params
    from pipeline.report import _revision

    rev = _revision()
    marked = rev.endswith(" with uncommitted changes")
    params = ROOT / "params.yaml"
    return {"commit": rev.removesuffix(" with uncommitted changes"), "uncommitted_changes": marked,
            "profile": load_params(params).get("profile", "?") if params.exists() else "?",
            "cpus": os.cpu_count(), "cpu": _cpu_model()}


def record(clock: StageClock, total_s: float, rc: int, command: list[str], started_utc: str,
           where: dict) -> dict:
    ran = [s for s in clock.stages if "wall_s" in s]
    stage_sum = sum(s["wall_s"] for s in ran)
    return {"command": " ".join(command), "started_utc": started_utc, "returncode": rc,
            "total_s": round(total_s, 1), "stages_run": len(ran),
            "stages_skipped": sum(1 for s in clock.stages if s.get("skipped") or s.get("cached")),
            "stage_s_sum": round(stage_sum, 1), "dvc_between_stages_s": round(total_s - stage_sum, 1),
            **where, "stages": clock.stages}


def markdown(doc: dict) -> str:
    """The timing table: stages in the order they ran, each with its minutes and share of the run."""
    total = doc["total_s"] or 1.0
    lines = ["# Wall time of a `dvc repro` run", "",
             f"`{doc['command']}` started {doc['started_utc']} at commit {doc['commit']}"
             f"{' (with uncommitted changes)' if doc['uncommitted_changes'] else ''}, profile `{doc['profile']}`, "
             f"on {doc['cpus']} cores ({doc['cpu']}); exit code {doc['returncode']}.", "",
             f"**Whole run: {doc['total_s'] / 60:.1f} min** ({doc['stages_run']} stages run, "
             f"{doc['stages_skipped']} unchanged and skipped). A stage's time is from DVC starting it to its lock "
             "update: its command's whole process (imports, training, checks) and DVC's hashing of its outputs; "
             f"DVC's checks between stages took {doc['dvc_between_stages_s'] / 60:.1f} min.", "",
             "| stage | min | share |", "|---|---|---|"]
    for s in doc["stages"]:
        if s.get("skipped") or s.get("cached"):
            lines.append(f"| {s['stage']} | {'skipped (unchanged)' if s.get('skipped') else 'from the run cache'} | |")
        elif "wall_s" in s:
            lines.append(f"| {s['stage']}{' (failed)' if s.get('failed') else ''} | {s['wall_s'] / 60:.1f} | "
                         f"{100 * s['wall_s'] / total:.0f} % |")
    return "\n".join(lines) + "\n"


def write(doc: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(doc))


HEADER = "# time_repro "


def from_log(path: Path) -> tuple[StageClock, float, dict]:
    """Stage times from a log written by ``--log``: a header line with the run's provenance and exit code, then
    DVC's lines, each prefixed with seconds since the run's start (``123.4s ...``)."""
    clock, last, head = StageClock(), 0.0, {}
    for text in path.read_text().splitlines():
        if text.startswith(HEADER):
            head = json.loads(text[len(HEADER):])
        elif m := re.match(r"\s*(\d+(?:\.\d+)?)s\s(.*)", text):
            last = float(m.group(1))
            clock.line(m.group(2), last)
    rc = head.get("returncode")
    clock.finish(last, failed=bool(rc))
    return clock, last, head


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
    if args.from_log:
        if not args.from_log.exists():
            raise SystemExit(f"--from-log {args.from_log}: no such file")
        clock, total, head = from_log(args.from_log)
        if not head:
            raise SystemExit(f"--from-log {args.from_log}: no '{HEADER.strip()}' header line; was it written by --log?")
        where = {k: head.get(k, "?") for k in ("commit", "uncommitted_changes", "profile", "cpus", "cpu")}
        write(record(clock, total, head.get("returncode", -1), head.get("command", "dvc repro").split(),
                     head.get("started_utc", "?"), where), args.out)
        return
    where, started = provenance(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    clock, t0, rc = StageClock(), time.monotonic(), -1
    log = args.log.open("w") if args.log else None
    if log:
        log.write(HEADER + json.dumps({"command": " ".join(command), "started_utc": started, **where}) + "\n")
    # DVC's output and the stages' go through as they come: unbuffered children, carriage returns (progress bars)
    # kept as they are (newline="": a line ends at \r, \n or \r\n and keeps its ending)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    try:
        for text in io.TextIOWrapper(proc.stdout, encoding="utf-8", errors="replace", newline=""):
            t = time.monotonic() - t0
            sys.stdout.write(text)
            sys.stdout.flush()
            clock.line(text, t)
            if log and text.endswith("\n"):  # the log keeps whole lines only, not each refresh of a bar
                log.write(f"{t:.1f}s {text}")
        rc = proc.wait()
    finally:  # an interrupted run (Ctrl-C) still leaves its record, marked with the exit code it got
        if proc.poll() is None:
            proc.terminate()
            rc = proc.wait()
        total = time.monotonic() - t0
        clock.finish(total, failed=rc != 0)
        doc = record(clock, total, rc, command, started, where)
        write(doc, args.out)
        if log:
            end = {"returncode": rc, "command": " ".join(command), "started_utc": started, **where}
            log.write(HEADER + json.dumps(end) + "\n")
            log.close()
    print(f"[time_repro] whole run {total / 60:.1f} min, {doc['stages_run']} stages run: {args.out.with_suffix('.md')}")
    if rc:
        raise SystemExit(rc)


if __name__ == "__main__":
    main()
