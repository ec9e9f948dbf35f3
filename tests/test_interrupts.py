"""Interrupted commands leave nothing behind (issue 14, classes 9 and 10):
a SIGKILLed ``reproduce`` leaves no temporary file after the next run and a
folder whose manifest matches it; a SIGTERMed ``certify`` leaves no worker."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sigterm_helpers import alive, children

from fixedtime._io import (INCOMPLETE_NAME, MANIFEST_NAME, TEMP_PREFIX, atomic_path, begin_output, finish_output,
                           remove_stale_temporaries, verify_manifest)

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _temps(folder):
    return [p for p in Path(folder).rglob(f"{TEMP_PREFIX}*")]


def test_manifest_and_marker(tmp_path):
    out = begin_output(tmp_path / "r")
    assert (out / INCOMPLETE_NAME).exists() and verify_manifest(out)
    (out / "a.txt").write_text("a")
    (out / "old.txt").write_text("from an earlier run")
    (out / f"{TEMP_PREFIX}a.txt.xyz").write_bytes(b"")  # left by a killed write
    finish_output(out, settings={"x": 1}, files=[out / "a.txt"])
    m = json.loads((out / MANIFEST_NAME).read_text())
    assert [f["path"] for f in m["files"]] == ["a.txt"] and m["files"][0]["bytes"] == 1
    assert m["stale"] == ["old.txt"] and m["settings"] == {"x": 1}
    assert not (out / INCOMPLETE_NAME).exists() and not _temps(out)
    assert verify_manifest(out) == []
    (out / "a.txt").write_text("changed")
    assert verify_manifest(out) == ["a.txt: size or hash differs from the manifest"]


def test_atomic_write_temp_is_recognised(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "x.txt") as tmp:
            assert tmp.name.startswith(TEMP_PREFIX)
            tmp.write_text("partial")
            raise RuntimeError
    assert list(tmp_path.iterdir()) == []
    (tmp_path / f"{TEMP_PREFIX}x.txt.abc.txt").write_text("stale")
    assert len(remove_stale_temporaries(tmp_path)) == 1


def test_sigkill_reproduce_then_rerun(tmp_path):
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "fixedtime", "reproduce", "--out", str(out), "--t-final", "0.2"]
    # a first run killed while it writes its files
    p = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in p.stdout:
            if "[3/4]" in line or "figures" in line:
                time.sleep(0.3)
                break
    finally:
        p.kill()
        p.wait(30)
    assert not (out / MANIFEST_NAME).exists()
    if out.exists():  # killed while writing: marked, never mistaken for a complete folder
        assert (out / INCOMPLETE_NAME).exists() or not any(out.iterdir())
    # the rerun completes, removes every stale temporary file and writes a matching manifest
    (out).mkdir(exist_ok=True)
    (out / f"{TEMP_PREFIX}REPORT.md.stale.md").write_bytes(b"")
    r = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert _temps(out) == []
    assert not (out / INCOMPLETE_NAME).exists()
    assert verify_manifest(out) == []
    names = {f["path"] for f in json.loads((out / MANIFEST_NAME).read_text())["files"]}
    assert {"REPORT.md", "metrics.csv", "metrics.json", "bounds.json"} <= names


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killed_certify_leaves_no_worker(sig, tmp_path):
    cmd = [sys.executable, "-m", "fixedtime", "certify", "--out", str(tmp_path / "c"), "--samples", "40",
           "--closed-loop-samples", "40", "--configs", "ctc,ftnsm", "--chunk-size", "10", "--workers", "2",
           "--t-final", "5", "--no-figures"]
    p = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    kids = []
    deadline = time.time() + 120
    while time.time() < deadline and p.poll() is None:
        kids = children(p.pid)
        if len(kids) >= 3:  # the resource tracker and two workers
            break
        time.sleep(0.2)
    if p.poll() is not None:
        pytest.skip("certify finished before it could be interrupted")
    grandkids = [g for k in kids for g in children(k)]
    time.sleep(1.0)
    p.send_signal(sig)
    p.wait(60)
    if sig == signal.SIGTERM:
        assert p.returncode == 143, p.stderr.read()
        assert "Traceback" not in p.stderr.read()
    deadline = time.time() + 15
    left = kids + grandkids
    while time.time() < deadline:
        left = [k for k in left if alive(k)]
        if not left:
            break
        time.sleep(0.2)
    for k in left:  # do not leave them running if the test fails
        os.kill(k, signal.SIGKILL)
    assert left == []
    assert not _temps(tmp_path)


def test_atomic_write_removes_old_temporaries_of_the_same_file(tmp_path):
    from fixedtime._io import write_text

    old = tmp_path / f"{TEMP_PREFIX}r.txt.killed.txt"
    old.write_text("")
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    recent = tmp_path / f"{TEMP_PREFIX}r.txt.running.txt"  # maybe another process still writing
    recent.write_text("")
    other = tmp_path / f"{TEMP_PREFIX}s.txt.killed.txt"
    other.write_text("")
    os.utime(other, (time.time() - 3600, time.time() - 3600))
    write_text(tmp_path / "r.txt", "x")
    assert not old.exists() and recent.exists() and other.exists()
