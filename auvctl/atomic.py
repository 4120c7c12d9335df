"""Files on disk: atomic writes, stale temporary files, the run-folder lock.

Writes
    :func:`write_files` writes the files of one artifact (data files, then the
    manifest) in two phases. Each file is first *staged*: written to a temporary
    file in its target folder, named ``.<name>.<pid>.<random>.tmp``, and fsynced.
    Only when every file is staged are they renamed into place (``os.replace``,
    atomic on POSIX), in the order given, and the folders fsynced. An OS error
    while staging (disk full, quota, read-only folder) removes the temporaries and
    replaces nothing, so the artifact on disk before the write, if any, is left as
    it was; it becomes :class:`~auvctl.errors.OutputError`, a one-line message.
    A process killed between two renames leaves new data files next to the old
    manifest: the manifest's recorded hashes then disagree with the data, so the
    artifact is refused on read and the pipeline makes it again.

Stale temporaries
    A process killed while staging leaves its temporary file. The pid in the name
    tells whose it is: :func:`remove_stale_temporaries` removes those of processes
    that no longer exist, before a file of the same name is staged and when a run
    folder is locked. A live writer's temporaries are never touched.

Lock
    :func:`run_folder_lock` takes an exclusive ``fcntl.flock`` on ``<folder>/.lock``
    without waiting (a second writer gets :class:`~auvctl.errors.RunFolderBusyError`
    "folder in use by pid N" at once, before it computes anything). The kernel
    releases a flock when its process dies, so the lock file of a killed run is
    harmless: the next run takes it. The holder removes the file when it is done
    (after checking, on acquiring, that the file it locked is still the one at the
    path, so a writer that opened the file just before it was removed retries
    instead of holding a lock on a deleted file). Creating the lock file is also
    the test that the folder can be written at all: an unwritable output folder is
    refused before any computation.

References: POSIX ``rename(2)`` (atomic replacement) and ``flock(2)`` (locks are
released when the last descriptor of the open file is closed, e.g. at exit).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import tempfile
from pathlib import Path

from .errors import OutputError, RunFolderBusyError

__all__ = ["LOCK_NAME", "write_files", "atomic_write_bytes", "remove_stale_temporaries", "run_folder_lock",
           "os_reason"]

#: the lock file of a run folder
LOCK_NAME = ".lock"

# .<target name>.<pid>.<mkstemp's random part, no dots>.tmp
_TEMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]+\.tmp$")

_HELD: dict = {}  # run folders locked by this process: resolved path -> [fd, depth]


def os_reason(exc: OSError) -> str:
    """The operating system's reason for ``exc``, e.g. 'No space left on device'."""
    return exc.strerror or str(exc) or type(exc).__name__


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: it exists, owned by someone else
        return True
    return True


def remove_stale_temporaries(folder, name: str | None = None, *, untagged: bool = False) -> list[Path]:
    """Remove the temporary files of dead writers in ``folder``; return those removed.

    Parameters
    ----------
    folder : path
    name : str, optional
        Only the temporaries of this target file name (default: of every file).
    untagged : bool
        Also remove temporaries without a pid in their name (written by an older
        auvctl); only safe while the folder's lock is held.
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not (entry.name.startswith(".") and entry.name.endswith(".tmp")):
            continue
        m = _TEMP.match(entry.name)
        if m:
            if (name is not None and m["name"] != name) or _pid_alive(int(m["pid"])):
                continue
        elif not untagged or (name is not None and not entry.name.startswith(f".{name}.")):
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            pass
    return removed


def _unlink(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _stage(path: Path, data: bytes) -> str:
    """Write ``data`` to a fsynced temporary next to ``path``; return the temporary's path."""
    remove_stale_temporaries(path.parent, path.name)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; artifacts are ordinary files
    except BaseException:
        _unlink(tmp)
        raise
    return tmp


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # not every file system syncs folders
        pass
    finally:
        os.close(fd)


def write_files(files) -> None:
    """Write ``files`` (a sequence of (path, bytes)) so that none or all are replaced.

    All are staged first; then they are renamed into place in the given order (put
    the manifest last). Raises :class:`~auvctl.errors.OutputError` on an OS error,
    after removing every temporary and every file of this write already renamed.
    """
    files = [(Path(p), bytes(d)) for p, d in files]
    staged = []
    current = None
    try:
        for path, data in files:
            current = path
            path.parent.mkdir(parents=True, exist_ok=True)
            staged.append((_stage(path, data), path))
    except BaseException as exc:
        for tmp, _ in staged:
            _unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"{current}: cannot write ({os_reason(exc)}); nothing was written") from exc
        raise
    placed = []
    try:
        for tmp, path in staged:
            current = path
            os.replace(tmp, path)
            placed.append(path)
    except BaseException as exc:
        for tmp, _ in staged[len(placed):]:
            _unlink(tmp)
        for path in placed:  # data files that no manifest describes
            _unlink(path)
        if isinstance(exc, OSError):
            raise OutputError(f"{current}: cannot write ({os_reason(exc)}); nothing was written") from exc
        raise
    for folder in {p.parent for p in placed}:
        _fsync_folder(folder)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file + fsync + rename)."""
    write_files([(path, data)])


def _read_pid(path: Path) -> str:
    try:
        text = path.read_text().strip()
    except OSError:
        return "?"
    return text if text.isdigit() else "?"


def _acquire(folder: Path) -> int:
    """Lock ``folder`` (it exists); return the locked descriptor of its lock file."""
    lock = folder / LOCK_NAME
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(f"{folder}: cannot write in the output folder ({os_reason(exc)}); "
                              f"nothing was computed") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunFolderBusyError(
                f"{folder}: folder in use by pid {_read_pid(lock)} (another auvctl command is writing "
                f"there); wait until it has finished, or write to another folder (-o)") from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file between our open and our lock: retry
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        os.fsync(fd)
    except OSError as exc:
        _unlink(lock)
        os.close(fd)
        raise OutputError(f"{folder}: cannot write in the output folder ({os_reason(exc)}); "
                          f"nothing was computed") from exc
    for sub in [folder, *(p for p in folder.rglob("*") if p.is_dir())]:
        remove_stale_temporaries(sub, untagged=True)
    return fd


@contextlib.contextmanager
def run_folder_lock(folder):
    """Hold the exclusive lock of run folder ``folder`` (created if missing) while in the block.

    Re-entrant within one process. Raises
    :class:`~auvctl.errors.RunFolderBusyError` when another process holds it and
    :class:`~auvctl.errors.OutputError` when the folder cannot be created or written.
    A folder this call created is removed again if it is left empty.
    """
    folder = Path(folder)
    key = str(folder.resolve())
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield folder
        finally:
            _HELD[key][1] -= 1
        return
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the output folder ({os_reason(exc)}); "
                          f"nothing was computed") from exc
    try:
        fd = _acquire(folder)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    _HELD[key] = [fd, 1]
    try:
        yield folder
    finally:
        del _HELD[key]
        _unlink(folder / LOCK_NAME)
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
        if created:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty: a run that wrote nothing leaves no folder
