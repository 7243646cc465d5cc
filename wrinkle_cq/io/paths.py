"""Files a command reads and writes: one notion of identity, and writers that never lose data.

**Identity.** Two spellings of a path (``./x``, ``../d/x``, absolute, a symlink, a hard link)
name the same file when they resolve to the same (device, inode); a path that does not exist
yet is identified by its resolved folder's (device, inode) and its name. :func:`plan` checks
every path of a command or a batch before any work starts: no output may be an input or another
output (one-line :class:`~wrinkle_cq.errors.OutputFileError`, exit 2, nothing written).

**Only regular files are replaced.** An output path that exists and is a folder, FIFO, device
or socket is refused; a symlink to a regular file has its target replaced (the link stays).

**Atomic, checked writes** (:func:`write_atomic`): the content goes to a temporary file in the
same folder (``.<name>.wq-<host>-<pid>-t<start>-XXXXXXXX.tmp``, an ASCII name, so OCCT's writers, which take UTF-8 only,
can write it whatever the target is called), is flushed and fsync'ed, checked by the caller's ``check`` (e.g. a PNG must
end with its IEND chunk), then renamed onto the target and the folder fsync'ed. Any ``OSError``
(a full disk, a quota, permissions, a name the file system refuses) becomes one line naming
the file and the cause; the temporary file is removed on every way out, a signal included
(the CLI turns SIGTERM and SIGHUP into an exception for that); what a process killed outright
(SIGKILL) left is removed by the next write in that folder (:func:`sweep`).

**Names as the OS gives them.** Paths are ``str`` with surrogate escapes for bytes that are not
UTF-8 (``os.fsdecode``); :func:`readable_alias` gives OCCT's readers an ASCII alias of such a file.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import hashlib
import os
import re
import socket
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputFileError, OutputFileError

PATH_MAX = 4096  # bytes of a whole path
NAME_MAX = 255  # bytes of one path component


def _fs(path) -> bytes:
    return os.fsencode(os.fspath(path))


def show(path) -> str:
    """A path for a one-line message: bytes that are not UTF-8 as \\xNN escapes."""
    return os.fsdecode(_fs(path)).encode("utf-8", "backslashreplace").decode("utf-8")


def check_readable(path: Path) -> None:
    """An input that can be read: it exists, is a regular file (not a folder, FIFO or device,
    which would block or never end), is not empty and opens."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{show(path)}: no such file") from None
    except OSError as exc:
        raise InputFileError(f"{show(path)}: cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{show(path)}: is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{show(path)}: is not a regular file (a FIFO, device or socket)")
    if st.st_size == 0:
        raise InputFileError(f"{show(path)}: the file is empty")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise InputFileError(f"{show(path)}: cannot be read ({exc.strerror})") from None


def check_name(path, what: str = "output") -> Path:
    """A path whose length the file system can take (PATH_MAX bytes, NAME_MAX per component)."""
    raw = _fs(path)
    if not raw:
        raise OutputFileError(f"the {what} path is empty")
    if len(raw) > PATH_MAX:
        raise OutputFileError(f"the {what} path is {len(raw)} bytes long (at most {PATH_MAX})")
    for part in raw.split(b"/"):
        if len(part) > NAME_MAX:
            raise OutputFileError(
                f"{show(path)}: a name in the {what} path is {len(part)} bytes long (at most {NAME_MAX})"
            )
    if b"\0" in raw:
        raise OutputFileError(f"{show(path)}: the {what} path holds a NUL byte")
    return Path(os.fsdecode(raw))


def identity(path) -> tuple:
    """(device, inode) of an existing file (symlinks followed); ``("new", device, inode, name)``
    of one that does not exist yet: the path resolved through its symlinks, a dangling one
    included (``d.json -> o.step`` is ``o.step``), as its folder's identity and its name."""
    p = Path(path)
    try:
        st = os.stat(p)
        return (st.st_dev, st.st_ino)
    except FileNotFoundError:
        pass
    except OSError:
        return ("unknown", os.path.realpath(p))
    real = Path(os.path.realpath(p))  # (follows a dangling link to the name it would create)
    try:
        st = os.stat(real.parent)
        return ("new", st.st_dev, st.st_ino, real.name)
    except OSError:
        return ("new", str(real.parent), real.name)


def _kind(mode) -> str:
    return (
        "folder"
        if stat.S_ISDIR(mode)
        else "FIFO"
        if stat.S_ISFIFO(mode)
        else "device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "socket"
        if stat.S_ISSOCK(mode)
        else "special file"
    )


def check_output(path, what: str = "output", *, make_folder: bool = False) -> Path:
    """One output path, before any work: a name the file system can take, a folder that exists
    (or is made, for batch templates) and is writable, and nothing there but a regular file."""
    p = check_name(path, what)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputFileError(f"{show(p)}: cannot use this {what} path ({exc.strerror})") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputFileError(f"{show(p)}: the {what} path is a {_kind(st.st_mode)}: only regular files are replaced")
    target = Path(os.path.realpath(p)) if os.path.lexists(p) else p  # (a dangling link: where it points)
    folder = target.parent if str(target.parent) else Path(".")
    if make_folder and not folder.exists():
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputFileError(f"{show(p)}: cannot make the folder {show(folder)} ({exc.strerror})") from None
    if not folder.is_dir():
        raise OutputFileError(f"{show(p)}: folder {show(folder)} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputFileError(f"{show(p)}: folder {show(folder)} is not writable")
    probe = None
    try:  # (root passes os.access everywhere: a read-only mount, /proc, /dev/fd are found by trying)
        fd, probe = tempfile.mkstemp(prefix=f".wq-probe.wq-{_writer()}-", suffix=".tmp", dir=folder)
        _live(add=probe)  # (a signal now: removed by the clean stop; a SIGKILL: by the next sweep)
        os.close(fd)
    except OSError as exc:
        raise OutputFileError(
            f"{show(p)}: folder {show(folder)} takes no new files ({exc.strerror}); nothing was written"
        ) from None
    finally:
        if probe is not None:
            with contextlib.suppress(OSError):
                os.unlink(probe)
            _live(discard=probe)
    return p


@dataclass
class Plan:
    """The checked paths of one command: ``outputs`` [(path, what)] and ``inputs``."""

    outputs: list
    inputs: list


def plan(outputs, inputs=(), *, force: bool = False, make_folders: bool = False, force_option: bool = True) -> Plan:
    """Check every path a command will write (``outputs``: (path, what) pairs, None skipped)
    against each other and against what it reads (``inputs``: (path, what) pairs), before any
    work. ``force`` lets the *first* output be the *first* input (``--force``: the model);
    nothing else may be (a curve file, a job file, another output). ``force_option``: the
    command has ``--force`` (its refusal says so)."""
    outs = [(p, w) for p, w in outputs if p is not None]
    ins = [(p, w) for p, w in inputs if p is not None]
    for p, w in outs:
        check_output(p, w, make_folder=make_folders)
    seen: dict = {}
    for k, (p, w) in enumerate(outs):
        key = identity(p)
        if key in seen:
            q, v = seen[key]
            raise OutputFileError(f"{show(p)}: the {w} and the {v} ({show(q)}) are the same file")
        seen[key] = (p, w)
        for j, (q, v) in enumerate(ins):
            if Path(q).exists() and identity(q) == key and not (force and k == 0 and j == 0):
                hint = " (use --force to allow it)" if k == 0 and j == 0 and force_option else ""
                raise OutputFileError(f"{show(p)}: the {w} would overwrite the {v}{hint}")
    return Plan(outs, ins)


# ------------------------------------------------------------------------------ writing

_LIVE: set = set()  # temporary files being written (removed on any way out)
_WATCHERS: list = []  # told of every change of _LIVE (the CLI's native stop: wrinkle_cq.apps.watchdog)


_WRITTEN: collections.deque = collections.deque(maxlen=8)  # the files write_atomic last completed


def written_since(reset: bool = False) -> list:
    """The files :func:`write_atomic` completed (the last 8) since the last reset; ``reset``
    starts anew (a command's or a job's start)."""
    if reset:
        _WRITTEN.clear()
    return list(_WRITTEN)


def with_written(exc: OutputFileError) -> OutputFileError:
    """``exc`` (a write refused) saying also which files were written before it: its "nothing
    was written" is about its own file only."""
    done = [show(p) for p in _WRITTEN]
    if not done:
        return exc
    msg = str(exc).replace("; nothing was written", "")
    return OutputFileError(f"{msg}; that file was not written, {', '.join(done)} {'was' if len(done) == 1 else 'were'}")


def on_live_change(callback) -> None:
    """Call ``callback(names)`` with the temporary files being written whenever they change."""
    _WATCHERS.append(callback)


def _live(add=None, discard=None) -> None:
    if add is not None:
        _LIVE.add(add)
    if discard is not None:
        _LIVE.discard(discard)
    for cb in _WATCHERS:
        cb(tuple(_LIVE))


def _fsync_folder(folder) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _oserror(path, exc: OSError) -> OutputFileError:
    reason = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        reason = "no space left on the device" if exc.errno == errno.ENOSPC else "disk quota exceeded"
    return OutputFileError(f"{show(path)}: cannot write ({reason}); nothing was written")


def write_atomic(path, write_to, *, check=None, what: str = "output") -> Path:
    """Write ``path`` through ``write_to(tmp)`` (a ``str`` path of a temporary file in the same
    folder), atomically: flush + fsync, ``check(tmp)`` (raise to refuse the content), rename,
    fsync the folder. Either the complete new file is in place or the old one is untouched and
    no temporary file is left. Any OSError becomes a one-line :class:`OutputFileError`."""
    out = check_output(path, what)
    target = Path(os.path.realpath(out)) if os.path.lexists(out) else out  # a symlink keeps pointing
    folder = target.parent if str(target.parent) else Path(".")
    sweep(folder)  # what a killed run left here
    try:
        fd, tmp = tempfile.mkstemp(prefix=f"{_temp_prefix(target)}{_writer()}-", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _oserror(out, exc) from None
    _live(add=tmp)
    try:
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a written file gets the usual mode
        write_to(tmp)
        if os.path.getsize(tmp) == 0:
            raise OutputFileError(f"{show(out)}: writing produced an empty file; nothing was written")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        if check is not None:
            check(tmp)
        os.replace(tmp, target)
        _live(discard=tmp)
        _WRITTEN.append(out)
        _fsync_folder(folder)
    except OSError as exc:
        raise _oserror(out, exc) from None
    finally:
        if tmp in _LIVE:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            _live(discard=tmp)
    return out


def _temp_prefix(target) -> str:
    """``.<name>.wq-`` for a name OCCT can take (ASCII), else ``.<hash of the name>.wq-``."""
    name = _fs(Path(target).name)
    try:
        safe = name.decode("ascii")
    except UnicodeDecodeError:
        safe = hashlib.sha1(name).hexdigest()[:16]
    return f".{safe[:200]}.wq-"


def _host() -> str:
    """8 hex digits naming this machine in a temporary file's name (a shared folder's other
    machines have other process ids)."""
    return hashlib.sha1(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def _start_ticks(pid: int) -> str | None:
    """When process ``pid`` started, in clock ticks since boot (field 22 of ``/proc/<pid>/stat``):
    with the id, it names one process (an id is reused, the pair is not). None without /proc."""
    fields = _proc_stat(pid)
    return fields[19] if fields is not None and len(fields) > 19 else None


_WRITER: dict = {}  # pid -> this process's writer id (a fork is another process)


def _writer() -> str:
    """``<host>-<pid>-t<start>`` (``<host>-<pid>`` without /proc): who wrote a temporary file."""
    pid = os.getpid()
    if pid not in _WRITER:
        start = _start_ticks(pid)
        _WRITER[pid] = f"{_host()}-{pid}" + (f"-t{start}" if start is not None else "")
    return _WRITER[pid]


# .<name>.wq-<host>-<pid>[-t<start>]-<mkstemp's 8 characters>.tmp: a name only write_atomic makes
_OURS = re.compile(r"^\..+\.wq-([0-9a-f]{8})-([0-9]+)(?:-t([0-9]+))?-[a-z0-9_]{8}\.tmp$")


def _proc_stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/<pid>/stat`` after the command name (state first), or None where
    there is no /proc (not Linux) or the process is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].decode("ascii", "replace").split()
    except (OSError, IndexError):
        return None


def _alive(pid: int, start: str | None = None) -> bool:
    """Whether the writer ``pid`` (started at ``start`` ticks, when its temporary's name says)
    may still run. Gone: no such process, a zombie (a killed worker whose new parent has not
    reaped it yet: it writes nothing more), or another process under the same id (it started at
    another time: the id was reused). The start times are the kernel's own record, no clock."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # (another user's process: alive)
        return True
    fields = _proc_stat(pid)
    if fields is None:
        return True  # (no /proc: the id alone says it)
    if fields[0] in ("Z", "X"):
        return False
    return start is None or len(fields) <= 19 or fields[19] == start


def sweep(folder) -> list[str]:
    """Remove the temporary files of :func:`write_atomic` that a killed process (SIGKILL, a
    crash, a power cut) left in ``folder``: only names this tool makes, only regular files, only
    those of this machine whose process is gone (:func:`_alive`). Returns the names removed."""
    removed = []
    host = _host()
    with contextlib.suppress(OSError), os.scandir(folder) as entries:
        for entry in entries:
            m = _OURS.match(entry.name)
            if m is None or m.group(1) != host or int(m.group(2)) == os.getpid():
                continue
            with contextlib.suppress(OSError):
                if entry.is_file(follow_symlinks=False) and not _alive(int(m.group(2)), m.group(3)):
                    os.unlink(entry.path)
                    removed.append(entry.name)
    return removed


def write_text(path, text: str, *, what: str = "report") -> Path:
    """A text file (JSON reports, sidecars), atomically and checked."""

    def _w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()

    return write_atomic(path, _w, what=what)


def check_png(tmp) -> None:
    """A PNG writer (VTK's, matplotlib's) that ran out of room leaves a truncated file: the
    content must start with the PNG signature and end with the IEND chunk."""
    with open(tmp, "rb") as fh:
        head = fh.read(8)
        fh.seek(max(0, os.path.getsize(tmp) - 12))
        tail = fh.read(12)
    if head != b"\x89PNG\r\n\x1a\n" or not tail.endswith(b"IEND\xaeB`\x82"):
        raise OSError(errno.ENOSPC if disk_full(tmp) else errno.EIO, "the PNG came out incomplete")


def check_tail(marker: bytes):
    """A check that a written text file ends with ``marker`` (DXF ``EOF``, SVG ``</svg>``)."""

    def _check(tmp) -> None:
        with open(tmp, "rb") as fh:
            fh.seek(max(0, os.path.getsize(tmp) - 64))
            if marker not in fh.read():
                raise OSError(errno.ENOSPC if disk_full(tmp) else errno.EIO, "the file came out incomplete")

    return _check


def disk_full(tmp) -> bool:
    """Whether the file system holding ``tmp`` has (nearly) no room left: what a writer that
    only says 'failed' most likely ran into."""
    with contextlib.suppress(OSError):
        st = os.statvfs(os.path.dirname(os.path.abspath(tmp)) or ".")
        return st.f_bavail * st.f_frsize < 1 << 20
    return False


def remove_live() -> None:
    """Remove temporary files still being written (a signal handler's last act)."""
    for tmp in list(_LIVE):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _live(discard=tmp)


@contextlib.contextmanager
def readable_alias(path):
    """A path OCCT's readers can open (they take UTF-8 ``str`` only): the path itself, or for a
    name with bytes that are not UTF-8 a symlink with an ASCII name in a temporary folder."""
    p = os.fspath(path)
    try:
        p.encode("utf-8")
        yield p
        return
    except UnicodeEncodeError:
        pass
    with tempfile.TemporaryDirectory(prefix="wq-") as d:
        link = os.path.join(d, "input" + "".join(Path(p).suffixes[-1:]).encode("ascii", "replace").decode())
        os.symlink(os.path.abspath(p), link)
        yield link
