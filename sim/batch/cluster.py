"""Connecting to Ray: a private local instance by default, an existing cluster by address.

    with ray_session(address=None, workers=2) as info:   # local: Ray started with 2 CPUs
        ...ray.remote tasks...
    info.address, info.workers, info.local

The address is `ray://host:port` (Ray Client), `host:port` (a cluster's GCS, from `ray start
--head`) or None / "local". Without an address, `RAY_ADDRESS` is used when it is set. A local
instance is always a new one (`address="local"`), never a cluster someone else started on the
machine, and it is shut down on leaving. Workers find this repository's packages through
PYTHONPATH (the package is installed editable in the venv too; the path also covers a plain
checkout): on a cluster every node needs this checkout (and its venv) at the same path. Ray's own
dashboard is off (it would need a port and a few hundred MB).

Both address forms are tested against a real head on the loopback (tests/sim/test_batch_cli.py):
`ray start --head --node-ip-address 127.0.0.1 --port P --ray-client-server-port C ...`, then
`--address 127.0.0.1:P` or `--address ray://127.0.0.1:C`. A head started without
`--node-ip-address` took the machine's outward address (its client server bound there) and a
ray://127.0.0.1 client timed out after 30 s: give the head the address its clients use."""
from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class RayInfo:
    address: str       # "local" or the address connected to
    workers: int       # CPUs the cluster offers (tasks that can run at once, one CPU each)
    local: bool


def default_workers() -> int:
    """The CPUs this process may run on (a container's or taskset's limit, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity call on this OS
        return max(1, os.cpu_count() or 1)


def resolve_address(address: str | None) -> str | None:
    """The address to connect to: the argument, else RAY_ADDRESS, else None (a local instance)."""
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address in (None, "", "local"):
        return None
    return address


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast on an address Ray would retry for minutes: not host:port / ray://host:port, or
    nothing listening there. "auto" (a cluster started on this machine) is left to Ray."""
    import socket

    if address == "auto":
        return
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"Ray address {address!r}: write host:port (a head's GCS, as `ray start --head` prints "
                         f"it) or ray://host:port (Ray Client), port 1..65535, or local")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s) as sock:
            grpc = _speaks_http2(sock, timeout_s)
    except OSError as err:
        raise ConnectionError(f"cannot reach the Ray cluster at {address!r}: {err.strerror or err} (is its head "
                              f"running? `ray start --head` prints the address)") from None
    if not grpc:
        # something else listens there (a web server, another service): ray.init would retry for minutes
        raise ConnectionError(f"no Ray cluster answers at {address!r}: something listens there but it does not "
                              f"speak gRPC (is it the head's GCS port, as `ray start --head` prints it, or its "
                              f"ray:// client port?)")


# HTTP/2 client preface and an empty SETTINGS frame: a gRPC server (the GCS, the Ray Client server)
# answers with a SETTINGS frame of its own (type 4); a web server answers with text or closes
_H2_HELLO = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def _speaks_http2(sock, timeout_s: float) -> bool:
    import time

    sock.settimeout(timeout_s)
    sock.sendall(_H2_HELLO)
    head = b""
    deadline = time.monotonic() + timeout_s
    try:
        while len(head) < 9 and time.monotonic() < deadline:
            chunk = sock.recv(9 - len(head))
            if not chunk:
                break
            head += chunk
    except OSError:  # a timeout or reset: not a gRPC server
        return False
    return len(head) == 9 and head[3] == 4


# Ray starts its workers at nice 15 so the raylet and the driver stay responsive; a batch's workers
# are the work itself, and at 15 a machine shared with anything at nice 0 starves them (measured:
# two nice-15 workers got less CPU together than one serial run beside the same load)
WORKER_NICENESS = 0


@contextmanager
def ray_session(address: str | None = None, workers: int | None = None) -> Iterator[RayInfo]:
    """Ray for the length of the block; `workers` only applies to a local instance, whose workers
    run at WORKER_NICENESS (a cluster's are as its head was started)."""
    import ray

    target = resolve_address(address)
    env = {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)}}
    if ray.is_initialized():
        ray.shutdown()
    if target is None:
        n = int(workers) if workers else default_workers()
        if n < 1:
            raise ValueError(f"workers must be at least 1, got {n}")
        # the raylet reads it from its environment when ray.init starts it
        os.environ.setdefault("RAY_worker_niceness", str(WORKER_NICENESS))
        ray.init(address="local", num_cpus=n, include_dashboard=False, log_to_driver=False,
                 runtime_env=env, logging_level="WARNING", configure_logging=True)
    else:
        check_address(target)
        try:
            ray.init(address=target, runtime_env=env, log_to_driver=False, logging_level="WARNING")
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise ConnectionError(f"cannot connect to the Ray cluster at {target!r}: {err}") from None
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        yield RayInfo(address=target or "local", workers=cpus, local=target is None)
    finally:
        ray.shutdown()
