"""The Dask cluster a campaign runs on: a local one over TLS with credentials made for the campaign, or a
scheduler the user names.

Local (no ``--scheduler``): ``distributed.security.Security.temporary()`` makes a throw-away certificate
authority and key for this campaign only; the scheduler, the workers and the client all require it
(``tls://127.0.0.1``), so no other process on the machine can connect, submit work or read results.

Remote (``--scheduler ADDRESS``): ``tcp://HOST:PORT`` (plain; for a trusted network) or ``tls://HOST:PORT``
with ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key`` (PEM files: the CA that signed the cluster's
certificates, this client's certificate and its key), or with the same three set in Dask's configuration
file (``~/.config/dask/distributed.yaml``, keys ``distributed.comm.tls.ca-file``,
``distributed.comm.tls.client.cert`` and ``distributed.comm.tls.client.key``). Other schemes, and
``tls://`` without credentials, are refused in one line before anything connects.

The scenario reaches the workers as one archive (``ShippedArchive``), registered with the scheduler as a
worker plugin (``ArchiveShipment``): every worker, also one that joins later or replaces a lost one, writes
it once into its own cache (``<cache>/campaign/<sha256>/scenario.ssp``), and a run there reads it from that
path (``shipped_archive``). Workers therefore share no filesystem with the client.

Loaded FMUs stay loaded: a second worker plugin (``InstanceReuse``) gives each worker an
orchestrator.fmu.InstancePool, so that a worker's runs after its first take their instances reset (fmi2Reset)
instead of reading, loading and instantiating the FMUs again (``worker_pool``).

Lost workers: the local cluster lets the scheduler run a task again on another worker ``RETRIES`` times
after the worker running it died (Dask's ``distributed.scheduler.allowed-failures``); a remote scheduler
keeps its own setting (Dask's default: 3).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from .cache import cache_root
from .errors import ScenarioError
from .fmu import InstancePool

SCHEMES = ("tcp", "tls")
#: Times a run whose worker died is started again on another worker (local cluster).
RETRIES = 2
CONNECT_TIMEOUT_S = 10


@dataclass(frozen=True)
class ClusterOptions:
    """Where a campaign's runs go: ``scheduler`` None for a local cluster of ``workers`` processes."""

    scheduler: str | None = None
    workers: int | None = None
    tls_ca_file: Path | None = None
    tls_cert: Path | None = None
    tls_key: Path | None = None


def remote_security(options: ClusterOptions) -> Any:
    """The Security of a connection to ``options.scheduler`` (None for tcp://); ScenarioError in one line for an
    unknown scheme, missing or unreadable credentials."""
    from distributed.security import Security

    address = str(options.scheduler)
    scheme, separator, rest = address.partition("://")
    if not separator or not rest or scheme not in SCHEMES:
        raise ScenarioError(f"--scheduler {address}: must be tcp://HOST:PORT or tls://HOST:PORT")
    files = {"--tls-ca-file": options.tls_ca_file, "--tls-cert": options.tls_cert, "--tls-key": options.tls_key}
    given = {flag: path for flag, path in files.items() if path is not None}
    if scheme == "tcp":
        if given:
            raise ScenarioError(f"--scheduler {address}: {', '.join(given)} need a tls:// scheduler")
        return None
    for flag, path in given.items():
        if not Path(path).is_file():
            raise ScenarioError(f"{flag} {path}: no such file")
    if given and len(given) < 3:
        missing = ", ".join(flag for flag in files if flag not in given)
        raise ScenarioError(f"--scheduler {address}: a TLS connection needs all three of --tls-ca-file, --tls-cert "
                            f"and --tls-key ({missing} missing)")
    if given:
        return Security(tls_ca_file=str(options.tls_ca_file), tls_client_cert=str(options.tls_cert),
                        tls_client_key=str(options.tls_key), require_encryption=True)
    security = Security()  # Dask's configuration file, if it names the credentials
    if not (security.tls_ca_file and security.tls_client_cert):
        raise ScenarioError(f"--scheduler {address}: a TLS connection needs credentials: give --tls-ca-file, "
                            "--tls-cert and --tls-key, or set distributed.comm.tls.* in Dask's configuration")
    return security


@contextlib.contextmanager
def dask_client(options: ClusterOptions, scratch: Path) -> Iterator[Any]:
    """A Client of the cluster the module docstring describes (closed, with a local cluster, on exit)."""
    from distributed import Client

    if options.scheduler:
        security = remote_security(options)
        try:
            client = Client(options.scheduler, timeout=CONNECT_TIMEOUT_S, security=security)
        except (OSError, ValueError, TypeError) as error:
            raise ScenarioError(f"--scheduler {options.scheduler}: cannot connect: {error}") from None
        with client:
            yield client
        return
    with _local_cluster(options.workers, scratch) as (cluster, security), Client(cluster, security=security) as client:
        yield client


@contextlib.contextmanager
def _local_cluster(workers: int | None, scratch: Path) -> Iterator[tuple[Any, Any]]:
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    security = Security.temporary()
    settings = {"temporary-directory": str(scratch), "distributed.scheduler.allowed-failures": RETRIES}
    with dask.config.set(settings):  # the spill folder inside the campaign's; lost workers' runs retried
        cluster = LocalCluster(n_workers=workers or None, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40, local_directory=str(scratch),
                               protocol="tls://", host="127.0.0.1", security=security)
        with cluster:
            yield cluster, security


@dataclass(frozen=True)
class ShippedArchive:
    """A campaign's scenario as it travels to the workers: its bytes and their SHA-256."""

    digest: str
    data: bytes

    @classmethod
    def of(cls, path: Path) -> "ShippedArchive":
        """The archive at ``path``."""
        data = Path(path).read_bytes()
        return cls(hashlib.sha256(data).hexdigest(), data)


def archive_path(digest: str) -> Path:
    """Where this machine's cache keeps the shipped archive of ``digest``."""
    return cache_root() / "campaign" / digest[:32] / "scenario.ssp"


def shipped_archive(digest: str) -> Path:
    """The archive of ``digest`` on this machine (ScenarioError if it never arrived)."""
    path = archive_path(digest)
    if not path.exists():
        raise ScenarioError(f"the campaign's scenario archive {digest[:12]}... did not reach this worker ({path})")
    return path


class ArchiveShipment(WorkerPlugin):
    """Writes a ShippedArchive into each worker's cache when the worker starts (or at once, if it runs)."""

    def __init__(self, archive: ShippedArchive):
        self.archive = archive
        self.name = f"cosim-archive-{archive.digest[:16]}"

    def setup(self, worker: Any) -> None:
        """Store the archive, atomically, unless this machine has it already."""
        path = archive_path(self.archive.digest)
        if path.exists():
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".scenario.{os.getpid()}.partial")
        partial.write_bytes(self.archive.data)
        os.replace(partial, path)


#: The name of the InstanceReuse plugin on every worker.
INSTANCE_REUSE = "cosim-instance-reuse"


class InstanceReuse(WorkerPlugin):
    """An InstancePool for each worker, its instances freed when the worker closes."""

    name = INSTANCE_REUSE

    def __init__(self) -> None:
        self.pool: InstancePool | None = None

    def setup(self, worker: Any) -> None:
        """A pool for this worker."""
        self.pool = InstancePool()

    def teardown(self, worker: Any) -> None:
        """Free the pool's instances."""
        if self.pool is not None:
            self.pool.close()


def worker_pool() -> InstancePool | None:
    """The InstanceReuse pool of the Dask worker running the calling task (None outside a worker, or if the
    worker has no such plugin)."""
    from distributed import get_worker

    try:
        worker = get_worker()
    except ValueError:
        return None
    plugin = worker.plugins.get(INSTANCE_REUSE)
    return getattr(plugin, "pool", None)
