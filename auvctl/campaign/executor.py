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
"""

from __future__ import annotations

import hashlib
import io
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ..artifacts import atomic_write_bytes
from .worker import CampaignJob, run_chunk

__all__ = ["chunk_plan", "chunk_path", "run_chunks", "load_chunks", "read_chunk"]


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


def load_chunks(folder: Path, plan, progress=None):
    """(done results, pending index lists); a chunk that does not verify is pending again."""
    say = progress or (lambda msg: None)
    done, pending = [], []
    for idx in plan:
        p = chunk_path(folder, idx)
        if p.exists():
            arrays, why = read_chunk(p, idx)
            if arrays is not None:
                done.append(arrays)
                continue
            say(f"campaign: chunk {p} refused: {why}; computing it again")
        pending.append(idx)
    return done, pending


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


def run_chunks(job: CampaignJob, samples: int, chunk_size: int, folder: Path, *, workers=None,
               scheduler=None, progress=None) -> list[dict]:
    """Run every missing chunk; return all chunk results (done before + now)."""
    say = progress or (lambda msg: None)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plan = chunk_plan(samples, chunk_size)
    done, pending = load_chunks(folder, plan, say)
    if done:
        say(f"campaign: resuming, {sum(len(d['indices']) for d in done)} samples already done")
    bar = _Progress(samples, sum(len(d["indices"]) for d in done), say)
    if not pending:
        return done
    if scheduler is not None:
        try:
            from dask.distributed import Client
            from dask.distributed import as_completed as dask_completed
        except ImportError as exc:
            from ..errors import AuvctlError
            raise AuvctlError("--scheduler needs dask.distributed: pip install 'auvctl[cluster]'") from exc
        client = scheduler if not isinstance(scheduler, str) else Client(scheduler)
        try:
            job_f = client.scatter(job, broadcast=True, hash=False)
            futures = [client.submit(run_chunk, job_f, idx, pure=False) for idx in pending]
            for fut in dask_completed(futures):
                res = fut.result()
                _save(folder, res)
                done.append(res)
                bar.update(len(res["indices"]))
        finally:
            if isinstance(scheduler, str):
                client.close()
        return done
    n = workers or os.cpu_count() or 1
    if n == 1:
        for idx in pending:
            res = run_chunk(job, idx)
            _save(folder, res)
            done.append(res)
            bar.update(len(idx))
        return done
    _warm_up(job)
    with ProcessPoolExecutor(max_workers=n) as pool:
        futures = [pool.submit(run_chunk, job, idx) for idx in pending]
        for fut in as_completed(futures):
            res = fut.result()
            _save(folder, res)
            done.append(res)
            bar.update(len(res["indices"]))
    return done
