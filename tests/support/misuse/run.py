"""Run misuse sequences (fmi2.py) in child processes and collect what they found.

Each child takes a batch of seeds and says `start <seed>` before each sequence and `end <seed> <json>`
after it, with a `call ...` line before every FMI call. A child that dies (a signal, abort, a nonzero
exit) or stays silent past the timeout is blamed on the sequence it started last, with its last
calls; the rest of the batch runs on in a new child. A crash is then re-run alone to see whether it
reproduces from its seed. Also a command, in tests/: `python -m support.misuse.run BINARY FOLDER COUNT [--survey]`
prints a summary (--survey: go on after an oracle mismatch, to count crashes).
"""
from __future__ import annotations

import json
import os
import queue
import select
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

CHILD = "support.misuse.fmi2"  # run with -m, tests/ on the path
TESTS = str(Path(__file__).resolve().parents[2])
BATCH = 40
TAIL = 12  # calls kept for a crash report


def child_env() -> dict:
    """The environment of a fuzzing child: this one, tests/ first on the path (the children run as
    `python -m support.misuse.<module>`), faulthandler on (a crash prints its Python stack)."""
    path = os.pathsep.join(p for p in (TESTS, os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, "PYTHONFAULTHANDLER": "1"}


@dataclass
class Report:
    sequences: int = 0
    crashes: list = field(default_factory=list)   # {"seed", "how", "calls", "stderr", "reproduced"}
    hangs: list = field(default_factory=list)
    problems: list = field(default_factory=list)  # {"seed", "problems"}
    stats: Counter = field(default_factory=Counter)
    seconds: float = 0.0

    def summary(self) -> str:
        calls = sum(n for k, n in self.stats.items() if k.startswith("call "))
        return (f"{self.sequences} sequences, {calls} calls in {self.seconds:.1f} s: {len(self.crashes)} crashes, "
                f"{len(self.hangs)} hangs, {len(self.problems)} sequences with oracle mismatches")


def _lines(proc, timeout):
    """Yield stdout lines of proc; None when no line came within timeout seconds."""
    buffer, fd = b"", proc.stdout.fileno()
    while True:
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            yield line.decode("utf-8", "replace")
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            yield None
            continue
        chunk = os.read(fd, 65536)
        if not chunk:
            return
        buffer += chunk


def run_batch(config: dict, seeds: list[int], timeout: float, report: Report, lock) -> list[int]:
    """Run seeds in one child; returns the seeds it did not get to (after a crash or a hang)."""
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([sys.executable, "-m", CHILD, json.dumps({**config, "seeds": seeds})],
                                stdout=subprocess.PIPE, stderr=err, env=child_env())
        current, calls, done, hung = None, [], set(), False
        try:
            for line in _lines(proc, timeout):
                if line is None:
                    proc.kill()
                    hung = True
                    with lock:
                        report.hangs.append({"seed": current, "calls": calls[-TAIL:]})
                    break
                word, _, rest = line.partition(" ")
                if word == "start":
                    current, calls = int(rest), []
                elif word == "call":
                    calls.append(rest)
                elif word == "end":
                    seed, _, result = rest.partition(" ")
                    result = json.loads(result)
                    done.add(int(seed))
                    with lock:
                        report.sequences += 1
                        report.stats.update(result["stats"])
                        if result["problems"]:
                            report.problems.append({"seed": int(seed), "problems": result["problems"],
                                                    "calls": calls[-TAIL:]})
                    current = None
        finally:
            code = proc.wait()
            proc.stdout.close()
        if current is not None and not hung:
            err.seek(0)
            with lock:
                report.crashes.append({"seed": current, "how": code, "calls": calls[-TAIL:],
                                       "stderr": err.read().decode("utf-8", "replace")[-1500:]})
        elif code != 0 and current is None and len(done) < len(seeds):
            err.seek(0)
            raise RuntimeError(f"misuse child exited {code} between sequences: {err.read().decode()[-2000:]}")
    blamed = {current} if current is not None else set()
    return [s for s in seeds if s not in done and s not in blamed]


def fuzz(binary, folder, seeds, workers: int = 2, timeout: float = 30.0, strict: bool = True,
         wine: dict | None = None, batch: int = BATCH) -> Report:
    """Run every seed's sequence against binary (folder: the unzipped FMU; wine: wine.prepare's
    configuration, to call the win64 loader under wine instead); see the module docstring."""
    report, lock, work, errors = Report(), threading.Lock(), queue.Queue(), []
    seeds = list(seeds)
    for i in range(0, len(seeds), batch):
        work.put(seeds[i:i + batch])
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pneucosim-misuse-") as empty:  # a folder without resources
        config = {"binary": str(binary), "folder": str(folder), "strict": strict, "empty": empty, "wine": wine}

        def worker():
            try:
                while True:
                    try:
                        todo = work.get_nowait()
                    except queue.Empty:
                        return
                    rest = run_batch(config, todo, timeout, report, lock)
                    if rest:
                        work.put(rest)
            except Exception as exc:  # noqa: BLE001 - raised again below, in the caller's thread
                errors.append(exc)

        threads = [threading.Thread(target=worker) for _ in range(workers)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if errors:
            raise errors[0]
        for crash in report.crashes:  # does it come back from its seed alone?
            again = Report()
            run_batch(config, [crash["seed"]], timeout, again, lock)
            crash["reproduced"] = bool(again.crashes)
    report.seconds = time.perf_counter() - started
    return report


if __name__ == "__main__":
    binary, folder, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    result = fuzz(binary, folder, range(count), strict="--survey" not in sys.argv)
    print(result.summary())
    for crash in result.crashes:
        print("crash", crash["seed"], crash["how"], "reproduced" if crash["reproduced"] else "not reproduced",
              "| last call:", crash["calls"][-1:] or "-")
    for hang in result.hangs:
        print("hang", hang["seed"], "| last call:", hang["calls"][-1:] or "-")
    for p in result.problems[:20]:
        print("problem", p["seed"], p["problems"][:2])
