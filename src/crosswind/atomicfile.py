"""Atomic file replacement: nothing is ever half-written, even on SIGKILL or a power cut.

Write a temp file in the same directory, fsync it, rename it over the target, fsync the
directory. A crash at any point leaves either the old or the new file, never a mix; a stray
temp file (SIGKILL between write and rename) is harmless to readers of the target. A failed
write (disk full, the file size limit) raises and leaves the old file as it was.

A file that exists keeps its permission bits. A new one gets ``new_mode``: 0o600 by default
(state files), None for an output anyone may read (0o666 less the umask, as open() gives).
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

PRIVATE = 0o600


def _umask() -> int:
    try:  # Linux: read it without changing it (os.umask would, for every thread)
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def _mode_for(path: Path, new_mode: int | None) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~_umask() if new_mode is None else new_mode


def _named(exc: OSError, path: Path) -> OSError:
    """``exc`` naming the target, not the temp file (or nothing: a failed write() names none)."""
    if exc.filename is None or ".tmp" in str(exc.filename) or exc.filename2 is not None:
        return type(exc)(exc.errno, exc.strerror, str(path))
    return exc


def atomic_write_bytes(path: Path, data: bytes, *, new_mode: int | None = PRIVATE) -> None:
    """Replace ``path`` with ``data`` atomically (its directory is created if missing). An
    OSError names ``path``; the old file, if any, is then as it was."""
    path = Path(path)
    directory = path.parent
    try:
        directory.mkdir(parents=True, exist_ok=True)
        mode = _mode_for(path, new_mode)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise _named(exc, path) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), mode)
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, path) from None
        raise
    dir_fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dir_fd)  # make the rename itself durable
    finally:
        os.close(dir_fd)


def atomic_write_text(path: Path, text: str, encoding: str = "utf-8", *,
                      new_mode: int | None = PRIVATE) -> None:
    """Replace ``path`` with ``text`` atomically (see atomic_write_bytes)."""
    atomic_write_bytes(path, text.encode(encoding), new_mode=new_mode)


def figure_format(path: Path) -> str:
    """The matplotlib format a figure saved to ``path`` has: its suffix (png without one);
    ValueError naming the suffix and the formats when matplotlib cannot write it."""
    from matplotlib.backend_bases import FigureCanvasBase

    fmt = Path(path).suffix[1:].lower() or "png"
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise ValueError(f"{str(path)!r}: unsupported figure format {fmt!r} (use one of "
                         f"{', '.join('.' + k for k in sorted(supported))})")
    return fmt


def figure_path(path: Path) -> Path:
    """Where a figure for ``path`` goes: ``path`` itself, ``path``.png without a suffix."""
    path = Path(path)
    return path if path.suffix else path.with_name(path.name + ".png")


def atomic_savefig(fig: Any, path: Path, **savefig_kwargs: Any) -> Path:
    """``fig.savefig`` rendered in memory, then written atomically; the format is the suffix's
    (``figure_path``: png, and a .png added, without one). Returns the path written."""
    target = figure_path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=figure_format(target), **savefig_kwargs)
    atomic_write_bytes(target, buf.getvalue(), new_mode=None)
    return target


def figure_target_problem(path: Path) -> str | None:
    """Why a figure cannot be written to ``path`` (figure_path's rule), or None: an unknown
    format, a directory in the way, a directory that cannot be made; checked before the work
    that draws it."""
    target = figure_path(path)
    try:
        figure_format(target)
    except ValueError as exc:
        return str(exc)
    if target.is_dir():
        return f"{str(target)!r}: is a directory"
    problem = output_dir_problem(target.parent)
    return None if problem is None else f"{str(path)!r}: {target.parent}: {problem}"


def output_dir_problem(path: Path, *, writable: bool = True) -> str | None:
    """Why ``path`` cannot be (made) a directory to write into, or None if it can: checked
    before a long job, so that it does not fail at the end. ``writable`` False: only whether
    it is or can be a directory (for a check run as another user than the one who writes)."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            return "exists and is not a directory"
        if writable and not os.access(path, os.W_OK | os.X_OK):
            return "directory is not writable"
        return None
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"cannot be created: {parent} is not a directory"
    if writable and not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot be created: {parent} is not writable"
    return None


__all__ = ["PRIVATE", "atomic_savefig", "atomic_write_bytes", "atomic_write_text",
           "figure_format", "figure_path", "output_dir_problem"]
