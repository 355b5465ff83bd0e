"""The Dask cluster a batch runs on: a scheduler's address (``tcp://host:8786``), or ``local``
/ ``local:N`` for a cluster of N worker processes on this machine started for the run.

Before any work is submitted every worker's npr version is compared with this process's:
workers unpickle the job by reference (``nprcli.batch.render_one``), so another version would
run other code, or fail on arguments it does not know. dask and distributed are optional
(``pip install 'npr[dask]'``).
"""

from __future__ import annotations

import contextlib
import gc
import logging
import sys
from typing import Iterator

from nprcli.errors import NprError

SCHEDULER_SECONDS = 3.0     # a Dask scheduler must answer within this (then 5 s more to connect)
LOCAL = "local"
DASK_HINT = "a Dask scheduler needs 'pip install npr[dask]'"


def local_workers(address: str, default: int) -> int | None:
    """``local`` -> ``default``, ``local:N`` -> N; None for a scheduler address."""
    if address != LOCAL and not address.startswith(LOCAL + ":"):
        return None
    count = address[len(LOCAL) + 1:] if address != LOCAL else str(default)
    if not count.isdigit() or int(count) < 1:
        raise NprError(f"--scheduler {address}: expected local or local:N with N >= 1 workers")
    return int(count)


def npr_version() -> str:
    """This process's npr version (run on each worker)."""
    from nprcli import __version__

    return __version__


def check_worker_versions(versions: dict, mine: str) -> None:
    """``versions``: {worker address: its npr version, or the exception it raised}. NprError
    naming the first worker (by address) that runs another npr, or none at all."""
    for address in sorted(versions):
        theirs = versions[address]
        if isinstance(theirs, BaseException):
            why = _first_line(theirs)
            raise NprError(f"worker {address}: cannot run npr ({type(theirs).__name__}: {why}); "
                           f"install npr {mine} on every worker")
        if theirs != mine:
            raise NprError(f"worker {address} has npr {theirs}, this process npr {mine}: "
                           "install the same npr version on every worker")


def check_versions(client) -> None:
    check_worker_versions(client.run(npr_version, on_error="return"), npr_version())


@contextlib.contextmanager
def dask_client(address: str, default_workers: int) -> Iterator:
    """A Dask Client on ``address``, or on a local cluster for ``local[:N]`` (closed, with the
    cluster, on leaving); one NprError line when dask is missing or nothing answers."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise NprError(DASK_HINT) from None
    workers = local_workers(address, default_workers)
    if workers is None:
        client = connect_scheduler(address)
        try:
            yield client
        finally:
            client.close()
        return
    with local_cluster(workers) as cluster:
        from dask.distributed import Client

        client = Client(cluster, set_as_default=False)
        try:
            client.wait_for_workers(workers)
            yield client
        finally:
            client.close()


@contextlib.contextmanager
def local_cluster(workers: int) -> Iterator:
    """``workers`` single-threaded worker processes on 127.0.0.1, no dashboard, no memory limit
    (as a process pool has none), logs only for errors."""
    from dask.distributed import LocalCluster

    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, memory_limit=0, silence_logs=logging.ERROR)
    except Exception as exc:
        raise NprError(f"--scheduler local:{workers}: cannot start a local Dask cluster ({_first_line(exc)})") \
            from None
    try:
        yield cluster
    finally:
        cluster.close()


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _probe_tcp(address: str, seconds: float) -> None:
    """A refused or unroutable TCP address fails at once (Dask would retry until its timeout)."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp":
        return
    try:
        host, port = parts.hostname, parts.port or 8786
    except ValueError:
        host = None
    if not host:
        raise NprError(f"scheduler {address}: not a HOST:PORT address")
    try:
        socket.create_connection((host, port), timeout=seconds).close()
    except TimeoutError:
        raise NprError(f"scheduler {address}: no answer within {seconds:g} s") from None
    except OSError as exc:
        raise NprError(f"scheduler {address}: cannot connect ({exc.strerror or _first_line(exc)})") from None


def probe_scheduler(address: str, seconds: float = SCHEDULER_SECONDS) -> None:
    """Fail within about ``seconds`` unless a Dask scheduler answers at ``address``: a Client
    on a port that accepts connections but never answers waits forever."""
    import asyncio

    from distributed.comm import connect

    async def identify():
        comm = await connect(address, timeout=seconds)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    _probe_tcp(address, seconds)
    try:
        reply = asyncio.run(asyncio.wait_for(identify(), seconds))
    except (TimeoutError, asyncio.TimeoutError):
        raise NprError(f"scheduler {address}: no answer within {seconds:g} s") from None
    except Exception as exc:  # refused, reset, or something not Dask answering (garbage frames)
        raise NprError(f"scheduler {address}: cannot connect ({_first_line(exc)})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise NprError(f"scheduler {address}: what answers is not a Dask scheduler")


def connect_scheduler(address: str):
    """A Dask Client on ``address``, or one NprError line within seconds."""
    from dask.distributed import Client

    probe_scheduler(address)
    hook = sys.unraisablehook
    # a Client that failed to start complains from __del__ when collected: it is reported here
    sys.unraisablehook = lambda unraisable: None
    try:
        try:
            return Client(address, timeout=f"{SCHEDULER_SECONDS + 2:g}s", set_as_default=False)
        except Exception as exc:
            why = _first_line(exc)
        gc.collect()
    finally:
        sys.unraisablehook = hook
    raise NprError(f"scheduler {address}: cannot connect ({why})")
