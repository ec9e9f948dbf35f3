"""Fixtures of the scale-out tests: a local Dask cluster, a local Ray instance and a
throwaway PostgreSQL server, each started once for the module that uses it and torn
down after it (so nothing of them stays up during the rest of the suite).

The extras (``dask``, ``ray``, ``postgres``) and the PostgreSQL binaries are
needed; outside CI a missing one skips its tests with the install command, in CI
(``CI`` set) it fails them, so CI never passes by skipping.
"""

from __future__ import annotations

import glob
import importlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
# worker processes (Ray's are started by its raylet) import the helpers from here
os.environ["PYTHONPATH"] = os.pathsep.join([str(HERE)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


def need(module: str, extra: str):
    """Import ``module`` or skip (outside CI) / fail (in CI) naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        msg = f"needs {module}: pip install -e '.[{extra}]'"
        if os.environ.get("CI"):
            pytest.fail(f"{msg} ({exc})")
        pytest.skip(msg)


@pytest.fixture(scope="module")
def dask_executor():
    need("distributed", "dask")
    from fixedtime.executors import open_executor

    with open_executor("dask", workers=2) as ex:
        yield ex


@pytest.fixture(scope="module")
def ray_session():
    ray = need("ray", "ray")
    if ray.is_initialized():
        yield ray
        return
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1")
    try:
        yield ray
    finally:
        ray.shutdown()


# --- PostgreSQL ----------------------------------------------------------------------
def _pg_bin(name):
    found = shutil.which(name)
    if found:
        return found
    cands = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"),
                   key=lambda p: [int(x) if x.isdigit() else 0 for x in Path(p).parts[-3].split(".")])
    return cands[-1] if cands else None


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def postgres_url():
    """URL of a fresh PostgreSQL server on 127.0.0.1 (trust auth, user ``fixedtime``,
    database ``postgres``), in a temporary folder, stopped and deleted at the end."""
    need("psycopg", "postgres")
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if not (initdb and pg_ctl):
        msg = "needs the PostgreSQL server binaries (initdb, pg_ctl): apt-get install postgresql"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    base = Path(tempfile.mkdtemp(prefix="fixedtime-pg-"))
    prefix = []
    if os.geteuid() == 0:  # the server refuses to run as root: run it as the postgres account
        import pwd

        try:
            pw = pwd.getpwnam("postgres")
        except KeyError:
            pytest.fail("running as root needs a 'postgres' account to run the server (apt-get install postgresql)")
        os.chown(base, pw.pw_uid, pw.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    data, log = base / "data", base / "server.log"
    port = _free_port()
    subprocess.run(prefix + [initdb, "-D", str(data), "--auth=trust", "--username=fixedtime", "--no-sync",
                             "--encoding=UTF8", "--locale=C"], check=True, capture_output=True, timeout=300)
    opts = f"-p {port} -k {base} -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=50"
    started = subprocess.run(prefix + [pg_ctl, "-D", str(data), "-o", opts, "-l", str(log), "-w", "-t", "120",
                                       "start"], capture_output=True, text=True, timeout=180)
    try:
        if started.returncode != 0:
            raise RuntimeError(f"pg_ctl start failed: {started.stderr}\n{log.read_text() if log.exists() else ''}")
        yield f"postgresql://fixedtime@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(prefix + [pg_ctl, "-D", str(data), "-m", "immediate", "-w", "stop"], capture_output=True,
                       timeout=120)
        shutil.rmtree(base, ignore_errors=True)
