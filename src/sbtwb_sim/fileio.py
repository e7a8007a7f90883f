"""File output of the project: one atomic-write helper and staged output folders.

Every file the project writes (reports, JSON, PNG figures, controller files, parameter files,
recordings) goes through this module:

- :func:`write_atomic` writes text or bytes to a temporary file with a unique name
  (``tempfile.mkstemp``) in the target's own folder and renames it onto the target, so a failure
  or a Ctrl-C never leaves a half-written file, and the temporary file is removed on any failure.
- :func:`temp_path` is the same for writers that need a path (matplotlib's ``savefig``): a
  unique name beside the target, removed on failure, renamed on success;
  :func:`new_temp_file` and :func:`commit` are its two halves for a writer that keeps its file
  open across many calls (the Rerun recording, ``.<name>.<random>.part``).
- An error names the user's path (the target, or the output folder), never the temporary
  name it was written under.
- New files get the mode ``0o666 & ~umask`` (0644 under umask 022), as ``open()`` would give,
  not the 0600 of ``mkstemp``.
- :func:`staged_folder` builds an output folder (``sbtwb paper``, ``sbtwb validate``) in a
  temporary folder beside it and renames it into place at the end: an interrupted command
  leaves the previous folder (if any) as it was, and no half-written folder.

This module is neutral: the library and the commands both use it; it imports nothing of the
project but :mod:`sbtwb_sim.errors`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import InputError
from .testpoints import reached

__all__ = [
    "check_file_target",
    "commit",
    "file_mode",
    "new_temp_file",
    "prepare_out_dir",
    "staged_folder",
    "temp_path",
    "umask",
    "write_atomic",
]


def read_toml(path: str | Path, what: str = "TOML file") -> tuple[str, dict[str, Any]]:
    """Read a TOML file: its text and its table, or one :class:`InputError` naming the file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file should be, for the message when a folder is given ("a scenario file").

    Returns
    -------
    (str, dict)
        The text and the parsed document.

    Raises
    ------
    InputError
        A folder, a missing or unreadable file, or text that is not valid TOML (UTF-8).
    """
    file = str(path)
    path = Path(path)
    if path.is_dir():
        raise InputError(f"is a folder, not {what}", file=file)
    try:
        text = path.read_text(encoding="utf-8")
        return text, tomllib.loads(text)
    except FileNotFoundError:
        raise InputError("no such file", file=file) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not valid TOML ({exc})", file=file) from None
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", file=file) from None


def umask() -> int:
    """The process's current umask.

    Python has no read-only query: the mask is set and put back at once (two system calls), so
    a thread creating a file in between would see 022; the project writes from one thread.
    """
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets from ``open()``: ``0o666 & ~umask`` (0644 under umask 022)."""
    return 0o666 & ~umask()


def _folder_mode() -> int:
    return 0o777 & ~umask()


def new_temp_file(path: str | Path, suffix: str = ".part") -> Path:
    """Create an empty file with a unique name beside ``path``; the caller renames or deletes it.

    The name is ``.<name>.<random><suffix>`` in the target's folder (so that a rename onto the
    target is atomic), the mode that of :func:`file_mode`. For writers that keep the file open
    across many calls (a recording); others use :func:`temp_path` or :func:`write_atomic`.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=suffix)
    except OSError as exc:  # name the user's file, not the temporary one
        exc.filename = str(path)
        raise
    tmp = Path(name)
    try:
        os.close(fd)
        os.chmod(tmp, file_mode())  # mkstemp makes it 0600; the target gets open()'s mode
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def commit(tmp: str | Path, path: str | Path) -> Path:
    """Move a finished temporary file (from :func:`new_temp_file`) onto ``path``, atomically.

    On any exception (a Ctrl-C included) the temporary file is deleted and ``path`` is left as
    it was.
    """
    try:
        reached("writing")
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _named(exc, Path(tmp), Path(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(path)


@contextlib.contextmanager
def temp_path(path: str | Path, suffix: str = ".part") -> Iterator[Path]:
    """A unique temporary file beside ``path``, renamed onto ``path`` when the block succeeds.

    The temporary file (``.<name>.<random><suffix>`` in the target's folder, so the rename is
    atomic) exists and is empty when the block starts, with the mode of :func:`file_mode`. On
    any exception, ``KeyboardInterrupt`` included, it is deleted and the target is untouched.

    Parameters
    ----------
    path : str or Path
        The target file.
    suffix : str
        End of the temporary name (``.png`` for matplotlib, which picks the format from it).

    Yields
    ------
    Path
        The temporary file to write.
    """
    tmp = new_temp_file(path, suffix)
    try:
        yield tmp
        commit(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _named(exc, tmp, Path(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _named(exc: OSError, temporary: Path, target: Path) -> OSError:
    """``exc`` naming ``target`` (the user's path) where it named ``temporary`` (a temporary
    file or folder of this module, or a file inside it)."""
    for attr in ("filename", "filename2"):
        name = getattr(exc, attr, None)
        if isinstance(name, str | os.PathLike):
            name = os.fspath(name)
            if name == str(temporary) or name.startswith(str(temporary) + os.sep):
                setattr(exc, attr, str(target) + name[len(str(temporary)) :])
    return exc


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` atomically; see the module docs.

    Parameters
    ----------
    path : str or Path
        The target file. Its folder must exist.
    data : str or bytes
        The content.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The folder cannot be written, or ``path`` is a folder (nothing is left behind).
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    with temp_path(path, suffix=".tmp") as tmp, open(tmp, "wb") as handle:
        handle.write(raw)
    return path


def check_file_target(path: str | Path, option: str = "--out") -> Path:
    """Check, before the work that produces it, that the file ``path`` can be written.

    Raises
    ------
    InputError
        ``path`` is a folder, its folder does not exist, or no file can be created there (one
        line naming ``option`` and the path).
    """
    out = Path(path)
    folder = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise InputError("is a folder, not a file", key=option, value=str(path))
    if not folder.is_dir():
        raise InputError("its folder does not exist", key=option, value=str(path))
    _check_writable(folder, option, path)
    return out


def _check_writable(folder: Path, option: str, path: str | Path) -> None:
    """A file can be created in ``folder``, or an InputError naming ``option`` and ``path``."""
    try:
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".probe", delete=True)
        probe.close()
    except OSError as exc:
        raise InputError(
            f"cannot write there ({exc.strerror})", key=option, value=str(path)
        ) from None


def prepare_out_dir(path: str | Path, option: str = "--out") -> Path:
    """Create an output folder (and its parents), or raise InputError if it cannot be written.

    Raises
    ------
    InputError
        ``path`` is a file, or the folder cannot be created or written (one line naming
        ``option`` and the path).
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a folder", key=option, value=str(path))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot write there ({exc.strerror})", key=option, value=str(path)
        ) from None
    _check_writable(out, option, path)
    return out


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C or a SIGTERM back until the block is done (main thread only), then raise
    ``KeyboardInterrupt``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: received.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if received:
        raise KeyboardInterrupt


@contextlib.contextmanager
def staged_folder(path: str | Path, option: str = "--out") -> Iterator[Path]:
    """Build an output folder in a temporary folder beside it; move it into place at the end.

    The block writes into the yielded temporary folder (``.<name>.<random>.part`` in the
    target's parent, mode ``0o777 & ~umask``). When the block succeeds, the files of the
    temporary folder replace the same-named files of ``path`` (created if missing; other files
    already in ``path`` are kept), each by an atomic rename, and the temporary folder is
    removed. On any exception, Ctrl-C included, the temporary folder is deleted and ``path`` is
    left as it was.

    Parameters
    ----------
    path : str or Path
        The output folder.
    option : str
        The option named in errors.

    Yields
    ------
    Path
        The temporary folder to write into.

    Raises
    ------
    InputError
        ``path`` is a file, or its parent cannot be created or written.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a folder", key=option, value=str(path))
    parent = out.parent if str(out.parent) else Path(".")
    blocking = next((p for p in (parent, *parent.parents) if p.exists()), None)
    if blocking is not None and not blocking.is_dir():
        raise InputError(f"{str(blocking)!r} is a file, not a folder", key=option, value=str(path))
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.", suffix=".part"))
    except OSError as exc:
        raise InputError(
            f"cannot write there ({exc.strerror})", key=option, value=str(path)
        ) from None
    try:
        os.chmod(stage, _folder_mode())
        yield stage
        reached("writing")
        with _sigint_deferred():  # the moves below are not cut short by a Ctrl-C
            _move_into(stage, out, option)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        raise _named(exc, stage, out) from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _move_into(stage: Path, out: Path, option: str) -> None:
    """Move the staged files into ``out``: one rename if ``out`` is new, else one per file."""
    if not out.exists():
        os.replace(stage, out)  # the common case: one rename of the whole folder
        return
    for item in sorted(stage.iterdir()):
        target = out / item.name
        if target.is_dir() and not item.is_dir():
            raise InputError(
                "is a folder; cannot replace it by a file", key=option, value=str(target)
            )
    for item in sorted(stage.iterdir()):
        os.replace(item, out / item.name)
    stage.rmdir()
