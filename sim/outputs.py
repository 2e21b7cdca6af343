"""Writing outputs safely: checked before the work starts, written whole, one writer at a time.

Every command follows the same three rules:

1. **Checked first.** :func:`check_output` refuses, before a run starts, an output
   that is a directory or a device, has the wrong suffix, is one of the command's
   inputs, or lies in a folder where no file can be created (it creates and removes
   a probe file there). These are bad input: one line, exit status 2.
2. **Written whole.** :func:`replacing` hands out a temporary file in the output's own
   folder and renames it over the output only once it is complete and synced
   (``os.replace`` is atomic within a file system), so a reader sees the old file or
   the new one, never half of one. A failed write (disk full) leaves the old file
   untouched and raises :class:`OutputError` (exit status 1).
3. **One writer.** :class:`OutputLock` takes an exclusive ``fcntl.flock`` on a lock
   file beside the output (``.NAME.lock``); a second ``run --out`` or ``sweep --out``
   on the same file is refused at once with a message naming the process that holds it.
"""

from __future__ import annotations

import errno
import fcntl
import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

from sim.scenario import ScenarioError


class OutputError(Exception):
    """An output could not be written while the command ran (disk full, I/O error); exit status 1."""


def describe(error: OSError) -> str:
    """``'No space left on device'``: the reason of an ``OSError`` without its file name."""
    return error.strerror or type(error).__name__


def check_output(path: Path, what: str, suffixes: tuple[str, ...], inputs: Iterable[Path | None] = ()) -> Path:
    """Refuse an output path that cannot be written as a whole file; return it.

    Args:
        path: the output file.
        what: how the message names it, e.g. ``"--out"``.
        suffixes: accepted suffixes (lower case, with the dot); the first is named in messages.
        inputs: files the command reads; writing one of them is refused.

    Raises:
        ScenarioError: one line naming ``what``, the path and what is accepted.
    """
    shown = f"{what} {str(path)!r}"
    try:
        _check_output(path, shown, suffixes, inputs)
    except OSError as error:  # a name too long for the file system, say
        raise ScenarioError(f"{shown}: cannot be written ({describe(error)})") from None
    return path


def _check_output(path: Path, shown: str, suffixes: tuple[str, ...], inputs: Iterable[Path | None]) -> None:
    if path.is_dir():
        raise ScenarioError(f"{shown}: is a directory; expected a file path ending in {suffixes[0]}")
    if path.suffix.lower() not in suffixes:
        raise ScenarioError(f"{shown}: expected a file name ending in {' or '.join(suffixes)}")
    if path.exists() and not path.is_file():
        raise ScenarioError(f"{shown}: not a regular file; expected a file path ending in {suffixes[0]}")
    for source in inputs:
        if source is not None and path.exists() and Path(source).exists() and os.path.samefile(path, source):
            raise ScenarioError(f"{shown}: is an input of this command; no command writes a file it reads")
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        descriptor, probe = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".probe")
        os.close(descriptor)
        os.unlink(probe)
    except OSError as error:
        raise ScenarioError(f"{shown}: cannot write in {str(folder)!r} ({describe(error)})") from None


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success, sync it and rename it to ``path``.

    The temporary name keeps ``path``'s suffix, so writers that choose a format by
    suffix (matplotlib) still do. On an exception nothing is renamed and the
    temporary file is removed; an ``OSError`` becomes :class:`OutputError`.
    """
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        descriptor, name = tempfile.mkstemp(dir=folder, prefix=f".{path.stem}.", suffix=f".partial{path.suffix}")
        os.close(descriptor)
    except OSError as error:
        raise OutputError(f"{path}: cannot be written ({describe(error)})") from None
    temporary = Path(name)
    try:
        yield temporary
        os.chmod(temporary, _file_mode())  # mkstemp makes it private; the output is an ordinary file
        sync(temporary)
        os.replace(temporary, path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot be written ({describe(error)}); the previous file is unchanged") from None
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def sync(path: Path) -> None:
    """Get ``path``'s data onto the disk (a full disk can show up only here)."""
    descriptor = os.open(path, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole (see :func:`replacing`)."""
    with replacing(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


class OutputLock:
    """An exclusive lock on one output file, held by one process at a time.

    The lock is an ``fcntl.flock`` on ``.NAME.lock`` beside the output, which holds
    the owner's process id. The kernel drops the lock when the process ends, even
    when it is killed, so a stale lock file never blocks the next run.

    Args:
        path: the output file.
        what: how the refusal names it, e.g. ``"--out"``.
    """

    def __init__(self, path: Path, what: str) -> None:
        self.path = path
        self.what = what
        self.lock_path = path.parent / f".{path.name}.lock"
        self._descriptor: int | None = None

    def __enter__(self) -> OutputLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            try:
                descriptor = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as error:  # a directory of that name, say
                raise ScenarioError(f"{self.what} {str(self.path)!r}: cannot be locked ({self.lock_path.name}: "
                                    f"{describe(error)})") from None  # fmt: skip
            try:
                fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                owner = os.read(descriptor, 32).decode("ascii", "replace").strip() or "?"
                os.close(descriptor)
                if error.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
                    raise ScenarioError(
                        f"{self.what} {str(self.path)!r}: cannot be locked ({describe(error)})") from None
                raise ScenarioError(
                    f"{self.what} {str(self.path)!r}: another packexplore process (pid {owner}) is writing it; "
                    "wait for it to end or choose another file"
                ) from None
            try:
                if os.stat(self.lock_path).st_ino == os.fstat(descriptor).st_ino:
                    break  # still the lock file on disk, not one its last owner just removed
            except FileNotFoundError:
                pass
            os.close(descriptor)
        os.ftruncate(descriptor, 0)
        os.write(descriptor, f"{os.getpid()}\n".encode("ascii"))
        self._descriptor = descriptor
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, traceback: TracebackType | None
    ) -> None:
        if self._descriptor is not None:
            self.lock_path.unlink(missing_ok=True)  # while still held: a waiting process then re-checks the inode
            os.close(self._descriptor)
            self._descriptor = None
