"""Run a ``fixedtime`` command in a real subprocess, send it SIGTERM when a line of its
output matches, and report how it ended: exit code, output, and the processes it had
started that are still alive afterwards (read from /proc)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")


def env():
    e = dict(os.environ)
    e["PYTHONPATH"] = SRC + os.pathsep + e.get("PYTHONPATH", "")
    e["PYTHONUNBUFFERED"] = "1"
    return e


def children(pid):
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
    return kids


def descendants(pid):
    out, todo = [], [pid]
    while todo:
        kids = children(todo.pop())
        out += kids
        todo += kids
    return out


def alive(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@dataclass
class Ended:
    returncode: int | None
    stdout: str
    stderr: str
    seconds: float            # from the signal to the exit
    signalled: bool           # False: the command ended before the moment came
    leftover: list = field(default_factory=list)  # descendants still alive 15 s after the exit
    after: list = field(default_factory=list)     # the stderr lines written after the signal

    @property
    def stderr_lines(self):
        return [ln for ln in self.stderr.splitlines() if ln.strip()]


def terminate_when(argv, pattern, *, delay=0.0, start_timeout=600, exit_timeout=60, sig=signal.SIGTERM, cwd=None):
    """Start ``python -m fixedtime *argv``; once a line of its stdout or stderr matches
    ``pattern`` (a regex), wait ``delay`` seconds and send ``sig``; wait for the exit."""
    p = subprocess.Popen([sys.executable, "-m", "fixedtime", *map(str, argv)], env=env(), cwd=cwd,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = [], []
    seen = threading.Event()
    rx = re.compile(pattern)

    def pump(stream, sink):
        for line in stream:
            sink.append(line)
            if rx.search(line):
                seen.set()

    threads = [threading.Thread(target=pump, args=(p.stdout, out), daemon=True),
               threading.Thread(target=pump, args=(p.stderr, err), daemon=True)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + start_timeout
    while not seen.is_set() and p.poll() is None and time.monotonic() < deadline:
        seen.wait(0.05)
    if p.poll() is not None:
        for t in threads:
            t.join(10)
        return Ended(p.returncode, "".join(out), "".join(err), 0.0, False)
    if not seen.is_set():
        p.kill()
        p.wait()
        raise AssertionError(f"{pattern!r} never appeared in {start_timeout} s:\n{''.join(out)}\n{''.join(err)}")
    time.sleep(delay)
    kids = descendants(p.pid)
    t0 = time.monotonic()
    p.send_signal(sig)
    before = len(err)
    try:
        p.wait(exit_timeout)
    except subprocess.TimeoutExpired:
        kids += descendants(p.pid)
        p.kill()
        p.wait()
        for k in kids:
            if alive(k):
                os.kill(k, signal.SIGKILL)
        raise AssertionError(f"no exit {exit_timeout} s after the signal:\n{''.join(out)}\n{''.join(err)}")
    seconds = time.monotonic() - t0
    for t in threads:
        t.join(10)
    left = kids
    end = time.monotonic() + 15
    while time.monotonic() < end:
        left = [k for k in left if alive(k)]
        if not left:
            break
        time.sleep(0.2)
    for k in left:  # do not leave them running when the test fails
        os.kill(k, signal.SIGKILL)
    after = [ln for ln in "".join(err[before:]).splitlines() if ln.strip()]
    return Ended(p.returncode, "".join(out), "".join(err), seconds, True, left, after)


#: a chunk's progress line on stderr ("[  3/17] closed ctc runs 20-29  (...)", certify's)
PROGRESS = re.compile(r"^\[ *\d+/\d+\] ")


def assert_clean_termination(r: Ended, command: str, *, within=10.0):
    """Exit 143 within ``within`` seconds, one line on stderr after the signal (its progress
    lines before it aside), no traceback, no process left."""
    assert r.signalled, f"{command} finished before the signal:\n{r.stdout}\n{r.stderr}"
    assert r.returncode == 143, (r.returncode, r.stderr)
    # a progress line of a chunk that finished before the signal may reach the pipe reader
    # after it was sent (chunks take milliseconds): it is work done, not a reaction to the
    # signal; anything else after the signal but the one line is a failure
    after = list(r.after)
    while len(after) > 1 and PROGRESS.match(after[0]):
        after.pop(0)
    assert after == [f"fixedtime {command}: terminated"], r.stderr
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr
    assert r.seconds <= within, r.seconds
    assert r.leftover == [], r.leftover
