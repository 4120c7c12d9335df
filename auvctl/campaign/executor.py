"""Where campaign chunks run: a local process pool or an existing Dask cluster.

Both paths call the same :func:`auvctl.campaign.worker.run_chunk` on the same
chunks; each finished chunk is written at once (atomically) to the chunk folder,
so an interrupted campaign resumes with the chunks that are missing. Each chunk
file carries its own hash (``_sha256``: sha256 of the chunk folder's name and of
every array's name, dtype, shape and bytes), checked whenever a chunk is read: a
chunk that was edited, damaged or copied from another campaign's folder is
refused, said so, and computed again (the campaign manifest also records each
chunk file's sha256). Results do
not depend on the number of workers or the order of completion (each sample's
random streams derive from (campaign seed, sample index)).

Dask: start a scheduler and workers on the cluster machines, e.g.
``dask scheduler`` (prints ``tcp://HOST:8786``) and ``dask worker tcp://HOST:8786
--nworkers 2 --nthreads 1`` on each machine (auvctl installed there too), then
``auvctl campaign SPEC --scheduler tcp://HOST:8786``.

Security: the client unpickles what the scheduler returns, so a hostile scheduler or
worker can run code in the client's process. :func:`connect_scheduler` therefore
refuses a scheduler that is not on this machine (loopback) unless the connection uses
TLS (``tls://`` with distributed's :class:`~distributed.Security`: a CA and a client
certificate, which the scheduler checks, i.e. mutual authentication) or the caller
says explicitly that the network is trusted (``allow_insecure``, the command line's
``--insecure-scheduler``). Chunk results are validated (type, shape, finite values)
before use; this limits what a faulty worker can do to the results, not what a hostile
one can do when it is unpickled.

Worker lifetime: local workers exit when the campaign process dies (Linux
``PR_SET_PDEATHSIG`` and a parent watchdog in each worker), so a killed campaign
leaves no process behind.
"""

from __future__ import annotations

import hashlib
import io
import ipaddress
import os
import socket
import time
import zipfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ..artifacts import atomic_write_bytes
from ..errors import AuvctlError, SimulationError
from .worker import METRIC_NAMES, CampaignJob, run_chunk, worker_init

__all__ = ["chunk_plan", "chunk_path", "run_chunks", "load_chunks", "read_chunk", "connect_scheduler",
           "security_from", "is_loopback_address", "check_chunk_result", "run_tasks"]


def chunk_plan(samples: int, chunk_size: int):
    return [list(range(s, min(s + chunk_size, samples))) for s in range(0, samples, chunk_size)]


def chunk_path(folder: Path, indices) -> Path:
    """The file of the chunk of samples ``indices`` in ``folder``."""
    return Path(folder) / f"chunk_{indices[0]:07d}_{indices[-1]:07d}.npz"


def _chunk_digest(folder: Path, arrays: dict) -> str:
    h = hashlib.sha256(Path(folder).name.encode("utf-8"))
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode("utf-8"))
        h.update(a.tobytes())
    return h.hexdigest()


def _save(folder: Path, result: dict):
    buf = io.BytesIO()
    arrays = {k: np.asarray(v) for k, v in result.items()}
    np.savez(buf, **arrays, _sha256=np.array(_chunk_digest(folder, arrays)))
    atomic_write_bytes(chunk_path(folder, list(result["indices"])), buf.getvalue())


def read_chunk(path: Path, indices=None) -> tuple[dict | None, str | None]:
    """(the chunk's arrays, None) if the chunk file verifies, else (None, why not)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - a damaged archive raises OSError, ValueError, BadZipFile, ...
        return None, f"unreadable ({type(exc).__name__}: {exc})"
    recorded = arrays.pop("_sha256", None)
    if recorded is None:
        return None, "no _sha256 (written by an older auvctl)"
    if str(recorded) != _chunk_digest(path.parent, arrays):
        return None, "edited or damaged after it was written (its sha256 differs)"
    if "indices" not in arrays or (indices is not None and list(arrays["indices"]) != list(indices)):
        return None, "holds other samples than its name says"
    return arrays, None


def load_chunks(folder: Path, plan, job: CampaignJob | None = None, say=None):
    """(done results, pending index lists).

    A chunk file that does not verify (its own sha256, see :func:`read_chunk`: edited,
    truncated, not an NPZ) or does not hold the chunk's results (checked with
    :func:`check_chunk_result` when ``job`` is given) is pending again: it is
    recomputed and rewritten.
    """
    say = say or (lambda msg: None)
    done, pending = [], []
    for idx in plan:
        p = chunk_path(folder, idx)
        if p.exists():
            arrays, why = read_chunk(p, idx)
            if arrays is not None and job is not None:
                try:
                    check_chunk_result(arrays, idx, job)
                except SimulationError as exc:
                    arrays, why = None, str(exc)
            if arrays is not None:
                done.append(arrays)
                continue
            say(f"campaign: chunk {p} refused: {why}; computing it again")
        pending.append(idx)
    return done, pending


def check_chunk_result(res, indices, job: CampaignJob) -> dict:
    """Check one chunk's results before use: keys, types, shapes, finite values.

    ``indices`` must come back unchanged; ``metrics`` is float
    (samples, scenarios, controllers, len(METRIC_NAMES)) with 0/1 in passed and
    diverged and finite values in every run that did not diverge (a diverged run may
    hold NaN or inf); ``values`` float (samples, parameters), finite. Raises
    SimulationError naming what is wrong.
    """
    def bad(what):
        return SimulationError(f"campaign chunk {indices[0]}..{indices[-1]}: the worker returned {what}; "
                               f"refusing the result")
    if not isinstance(res, dict) or set(res) != {"indices", "metrics", "values"}:
        raise bad(f"a {type(res).__name__}" + (f" with keys {sorted(map(str, res))}" if isinstance(res, dict) else "")
                  + " instead of the keys indices, metrics, values")
    if not all(isinstance(v, np.ndarray) for v in res.values()):
        raise bad("something other than numpy arrays")
    ind, met, val = res["indices"], res["metrics"], res["values"]
    n = len(indices)
    if ind.dtype.kind not in "iu" or ind.shape != (n,) or list(ind) != list(indices):
        raise bad(f"indices {ind.dtype} {ind.shape} that are not the chunk's {n} sample indices")
    shape = (n, len(job.scenarios), len(job.controllers), len(METRIC_NAMES))
    if met.dtype.kind != "f" or met.shape != shape:
        raise bad(f"metrics {met.dtype} {met.shape}, expected float {shape}")
    if val.dtype.kind != "f" or val.shape != (n, len(job.parameters)) or not np.all(np.isfinite(val)):
        raise bad(f"parameter values {val.dtype} {val.shape} (expected finite float {(n, len(job.parameters))})")
    flags = met[..., :2]
    if not np.all((flags == 0.0) | (flags == 1.0)):
        raise bad("passed/diverged flags other than 0 and 1")
    ok = met[..., 1] == 0.0
    if not np.all(np.isfinite(met[ok])):
        raise bad("non-finite metrics of a run that did not diverge")
    return res


def is_loopback_address(address: str) -> bool:
    """Whether a Dask address (``tcp://host:port``, ``tls://...``, ``inproc://...``) is on this machine.

    A host name counts only if every address it resolves to is a loopback address.
    """
    scheme, _, rest = address.rpartition("://")
    if scheme == "inproc":
        return True
    host = rest
    if host.startswith("["):
        host = host[1:host.find("]")] if "]" in host else host[1:]
    elif host.count(":") == 1:
        host = host.split(":")[0]
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except (OSError, UnicodeError):
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0].split("%")[0]).is_loopback for i in infos)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def security_from(tls_ca_file=None, tls_cert=None, tls_key=None, config_file=None):
    """A distributed.Security from TLS file options and/or a Dask configuration file.

    ``config_file``: YAML in Dask's configuration layout (``distributed.comm.tls.ca-file``,
    ``distributed.comm.tls.client.cert`` / ``.key``, ``distributed.comm.require-encryption``);
    explicit files override it. None when nothing is given (then the connection uses the
    user's Dask configuration, if any).
    """
    if not any((tls_ca_file, tls_cert, tls_key, config_file)):
        return None
    try:
        import dask
        from distributed import Security
    except ImportError as exc:
        raise AuvctlError("TLS options need dask.distributed: pip install 'auvctl[cluster]'") from exc
    settings = {}
    if config_file is not None:
        from ..yaml_file import read_yaml
        settings = _flatten(read_yaml(Path(config_file)))
    explicit = {"tls_ca_file": tls_ca_file, "tls_client_cert": tls_cert, "tls_client_key": tls_key}
    explicit = {k: str(v) for k, v in explicit.items() if v is not None}
    for name in explicit.values():
        if not Path(name).is_file():
            raise AuvctlError(f"TLS file {name} does not exist")
    try:
        with dask.config.set(settings):
            return Security(require_encryption=True, **explicit)
    except (TypeError, ValueError, OSError) as exc:
        raise AuvctlError(f"invalid Dask security settings{' in ' + str(config_file) if config_file else ''}: "
                          f"{exc}") from None


def connect_scheduler(address: str, security=None, allow_insecure: bool = False):
    """A dask.distributed Client to ``address``, refused when it would be unsafe.

    A scheduler that is not on a loopback address must be reached over TLS
    (``tls://`` with ``security``, see :func:`security_from`) unless ``allow_insecure``
    (only on a trusted, private network: the client unpickles the results).
    """
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise AuvctlError("--scheduler needs dask.distributed: pip install 'auvctl[cluster]'") from exc
    scheme = address.partition("://")[0] if "://" in address else "tcp"
    if scheme != "tls" and not allow_insecure and not is_loopback_address(address):
        raise AuvctlError(
            f"refusing the Dask scheduler {address}: it is not on this machine and the connection is not "
            f"encrypted or authenticated (results are unpickled: a hostile scheduler or worker could run code "
            f"here). Use tls://HOST:PORT with --tls-ca-file/--tls-cert/--tls-key or --dask-config FILE, or pass "
            f"--insecure-scheduler if the cluster is trusted and on a private network")
    try:
        return Client(address, security=security, timeout="30s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise AuvctlError(f"cannot connect to the Dask scheduler {address}: {exc}") from None



class _Progress:
    def __init__(self, total, already, say):
        self.total, self.done, self.say = total, already, say
        self.t0 = time.perf_counter()
        self.start_done = already

    def update(self, n):
        self.done += n
        dt = time.perf_counter() - self.t0
        rate = (self.done - self.start_done) / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        self.say(f"campaign: {self.done}/{self.total} samples ({100 * self.done / self.total:.0f} %), "
                 f"{rate:.1f} samples/s, ETA {eta:.0f} s")


def _warm_up(job: CampaignJob):
    # compile the simulation loop in the parent before forking workers
    run_chunk(job, [0])


def run_tasks(fn, shared, items, *, workers=None, scheduler=None, before_pool=None):
    """Yield ``(i, fn(shared, items[i]))`` for every item, in the order they finish.

    The one executor of the campaign and the sweep: ``scheduler`` (a dask.distributed
    Client, or an address for :func:`connect_scheduler`) runs the calls on a Dask cluster
    (``shared`` scattered once to every worker); else ``workers`` local processes (default:
    all cores; 1: in this process, in order). ``before_pool`` is called once before a
    local pool is started (e.g. to compile in the parent). Results do not depend on where
    a call ran: ``fn`` must compute from its arguments only. An exception raised by a call
    (or in the consumer) cancels the calls not yet started and propagates.
    """
    items = list(items)
    if not items:
        return
    if scheduler is not None:
        try:
            from dask.distributed import as_completed as dask_completed
        except ImportError as exc:
            raise AuvctlError("--scheduler needs dask.distributed: pip install 'auvctl[cluster]'") from exc
        client = scheduler if not isinstance(scheduler, str) else connect_scheduler(scheduler)
        futures = []
        try:
            shared_f = client.scatter(shared, broadcast=True, hash=False)
            futures = [client.submit(fn, shared_f, item, pure=False) for item in items]
            index = {f.key: i for i, f in enumerate(futures)}
            for fut in dask_completed(futures):
                yield index[fut.key], fut.result()
        finally:
            unfinished = [f for f in futures if not f.done()]
            if unfinished:
                client.cancel(unfinished)
            if isinstance(scheduler, str):
                client.close()
        return
    n = min(workers or os.cpu_count() or 1, len(items))
    if n == 1:
        for i, item in enumerate(items):
            yield i, fn(shared, item)
        return
    if before_pool is not None:
        before_pool()
    with ProcessPoolExecutor(max_workers=n, initializer=worker_init, initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(fn, shared, item): i for i, item in enumerate(items)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        except BaseException:  # a call's error, or the consumer stopped: start no further call
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def run_chunks(job: CampaignJob, samples: int, chunk_size: int, folder: Path, *, workers=None,
               scheduler=None, progress=None) -> list[dict]:
    """Run every missing chunk; return all chunk results (done before + now)."""
    say = progress or (lambda msg: None)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plan = chunk_plan(samples, chunk_size)
    done, pending = load_chunks(folder, plan, job, say)
    if done:
        say(f"campaign: resuming, {sum(len(d['indices']) for d in done)} samples already done")
    bar = _Progress(samples, sum(len(d["indices"]) for d in done), say)
    for i, res in run_tasks(run_chunk, job, pending, workers=workers, scheduler=scheduler,
                            before_pool=lambda: _warm_up(job)):
        res = check_chunk_result(res, pending[i], job)
        _save(folder, res)
        done.append(res)
        bar.update(len(res["indices"]))
    return done
