"""A real single-node Ray cluster on the loopback for tests: `ray start --head --block` on free ports
with its own temp dir, in its own process group (so stopping it kills exactly its processes, never
another user's Ray; `ray stop` would stop every Ray on the machine).

    with local_cluster(tmp_path, cpus=2) as c:
        c.address          # "127.0.0.1:<gcs port>", for ray.init(address=...) / --address
        c.client_address   # "ray://127.0.0.1:<client port>" (Ray Client)
"""
from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

RAY = Path(sys.executable).with_name("ray")


def free_ports(n: int) -> list[int]:
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


@dataclass
class Cluster:
    address: str
    client_address: str
    temp_dir: Path
    process: subprocess.Popen


@contextlib.contextmanager
def local_cluster(tmp: Path, cpus: int = 2, ready_timeout_s: float = 60.0, env: dict | None = None):
    # short temp dir: Ray's unix socket paths must stay under 108 characters
    temp_dir = Path(tempfile_dir())
    gcs, client, nm, om, agent_grpc, agent_http, metrics, renv = free_ports(8)
    cmd = [str(RAY), "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--port", str(gcs),
           "--ray-client-server-port", str(client), "--node-manager-port", str(nm), "--object-manager-port", str(om),
           "--dashboard-agent-grpc-port", str(agent_grpc), "--dashboard-agent-listen-port", str(agent_http),
           "--metrics-export-port", str(metrics), "--runtime-env-agent-port", str(renv),
           "--min-worker-port", "0", "--max-worker-port", "0",
           "--num-cpus", str(cpus), "--include-dashboard", "false", "--disable-usage-stats",
           "--temp-dir", str(temp_dir)]
    log = open(tmp / "ray-start.log", "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                            env=dict(os.environ, **(env or {})))
    try:
        deadline = time.monotonic() + ready_timeout_s
        for port, what in ((gcs, "GCS"), (client, "Ray Client server")):  # the client server comes up last
            while time.monotonic() < deadline:
                if proc.poll() is not None:
                    raise RuntimeError(f"ray start exited with {proc.returncode}: "
                                       f"{(tmp / 'ray-start.log').read_text()[-2000:]}")
                with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
                time.sleep(0.2)
            else:
                raise RuntimeError(f"ray start: no {what} on port {port} within {ready_timeout_s} s")
        yield Cluster(f"127.0.0.1:{gcs}", f"ray://127.0.0.1:{client}", temp_dir, proc)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=3)  # ray start --block takes ~20 s to wind down by itself: not waited for
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        _kill_leftovers(temp_dir)
        log.close()


def tempfile_dir() -> str:
    import tempfile

    return tempfile.mkdtemp(prefix="tlray", dir="/tmp")


def _kill_leftovers(temp_dir: Path) -> None:
    """Ray processes of this cluster that left the process group (they carry its temp dir or
    session in their command line): SIGKILL them, by pid."""
    me = os.getpid()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == me:
            continue
        try:
            cmdline = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(temp_dir) in cmdline:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(int(d.name), signal.SIGKILL)
