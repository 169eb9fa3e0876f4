"""Reading the files a user names: one checked open for every path input.

A path given by the user (scenario and its component files, soil file, measured profile, a
cached row) may be a device (``/dev/zero``, ``/dev/urandom``), a FIFO, a folder, a huge file or a
link to one.  :func:`read_user_file` refuses, in one line and before reading, anything that is not
a regular file (after following links) or is larger than the limit of its kind
(:data:`SIZE_LIMITS`); it opens with ``O_NONBLOCK``, so a FIFO swapped in after the check never
blocks, and reads at most the limit (a file that grows meanwhile is refused, not read whole).
:func:`check_out_path` does the same for a path to be written (``--out``).
"""
from __future__ import annotations

import copy
import errno
import os
import stat
import threading
import tomllib

from cachetools import LRUCache

from railviz.errors import ScenarioError, UserError, cut

MB = 1 << 20
# the largest file of each kind [bytes]: far above any real one, far below what exhausts memory
SIZE_LIMITS = {
    "scenario": 4 * MB,        # a scenario or one of its [compose] files (TOML)
    "soil": 4 * MB,            # a soil file (TOML)
    "profile": 64 * MB,        # a measured rail profile (CSV x_m,z_m: about 2 million rows)
    "cache row": 1 * MB,       # one cached sweep row (JSON, about 1 kB)
}


def _kind_of(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _os_error(label: str, exc: OSError, error=UserError) -> UserError:
    if exc.errno == errno.ENOENT:
        return error(f"{label}: file not found")
    if exc.errno == errno.ENAMETOOLONG:
        return error(f"{label}: file name too long for this system (at most 255 bytes a name, 4096 a path)")
    if exc.errno == errno.ENOTDIR:
        return error(f"{label}: a part of the path is not a folder")
    if exc.errno == errno.ELOOP:
        return error(f"{label}: too many levels of symbolic links")
    return error(f"{label}: cannot be read ({exc.strerror or exc})")


def exists(path) -> bool:
    """Whether ``path`` names something (False for a name the system refuses, too long or with NUL)."""
    try:
        os.stat(path)
    except (OSError, ValueError, TypeError):
        return False
    return True


def file_label(path, what: str = "") -> str:
    """How a message names a path: ``what`` then the path, cut when long."""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else path
    text = text if isinstance(text, str) and text.isprintable() else repr(text)   # a message stays one line
    text = cut(text, 160)
    return f"{what} {text!r}" if what else text


def read_user_file(path, kind: str, label: str | None = None, error=UserError) -> bytes:
    """The bytes of the regular file ``path`` (links followed), at most ``SIZE_LIMITS[kind]``;
    else ``error`` (a :class:`UserError` class) with one line ``label: why``."""
    limit = SIZE_LIMITS[kind]
    label = label if label is not None else file_label(path)
    try:
        path = os.fspath(path)
    except TypeError:
        raise error(f"{label}: is not allowed: a path must be a string") from None
    try:
        st = os.stat(path)                                  # follows links; opens nothing
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{label}: is {_kind_of(st.st_mode)}, not a regular file: give a {kind} file")
        if st.st_size > limit:
            raise error(f"{label}: {st.st_size:,} bytes is too large for a {kind} file (at most {limit:,} bytes)")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        try:
            st = os.fstat(fd)                               # what was opened, if it changed since the check
            if not stat.S_ISREG(st.st_mode):
                raise error(f"{label}: is {_kind_of(st.st_mode)}, not a regular file: give a {kind} file")
            chunks, size = [], 0
            while size <= limit:
                chunk = os.read(fd, min(limit + 1 - size, 1 << 20))
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
        finally:
            os.close(fd)
    except OSError as exc:
        raise _os_error(label, exc, error) from None
    except UserError:
        raise
    except ValueError as exc:                                # e.g. a NUL character in the path
        raise error(f"{label}: is not allowed as a path ({exc})") from None
    if size > limit:
        raise error(f"{label}: more than {limit:,} bytes is too large for a {kind} file")
    return b"".join(chunks)


def read_user_text(path, kind: str, label: str | None = None, error=UserError) -> str:
    """:func:`read_user_file` decoded as UTF-8 (a one-line ``error`` if it is not)."""
    data = read_user_file(path, kind, label, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        label = label if label is not None else file_label(path)
        raise error(f"{label}: not UTF-8 text (byte {exc.start}); a {kind} file is text") from None


_PARSED: LRUCache = LRUCache(maxsize=64)   # (kind, a file's text) -> its parsed TOML (read_user_toml)
_PARSED_LOCK = threading.Lock()
PARSED_TEXT_MAX = 64 * 1024                # longer texts are parsed every time (not kept)


def read_user_toml(path, kind: str, label: str | None = None) -> dict:
    """A user's TOML file (:func:`read_user_text`), parsed; one-line :class:`ScenarioError` otherwise.
    The file is read (and checked) every time, but a text parsed before is not parsed again (a
    scenario is loaded several times a sweep: parsing was half of its 1.6 ms); each caller gets
    its own copy."""
    label = label if label is not None else file_label(path)
    text = read_user_text(path, kind, label, ScenarioError)
    key = (kind, text) if len(text) <= PARSED_TEXT_MAX else None
    if key is not None:
        with _PARSED_LOCK:
            got = _PARSED.get(key)
        if got is not None:
            return copy.deepcopy(got)
    try:
        parsed = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{label}: not valid TOML ({cut(exc, 200)})") from None
    except RecursionError:
        raise ScenarioError(f"{label}: not valid TOML (nested too deeply)") from None
    if key is not None:
        with _PARSED_LOCK:
            _PARSED[key] = copy.deepcopy(parsed)
    return parsed


def check_out_path(path, what: str = "--out") -> str:
    """A path that can be written: not a folder, its folder exists, a name the system allows, and
    if it is a FIFO, one that a process reads (writing to an unread FIFO would block forever)."""
    label = file_label(path, what)
    try:
        text = os.fspath(path)
        st = os.stat(text)
    except FileNotFoundError:
        st = None
    except TypeError:
        raise UserError(f"{label} is not allowed: a path must be a string") from None
    except ValueError as exc:
        raise UserError(f"{label} is not allowed as a path ({exc})") from None
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise UserError(f"{label} is not allowed: file name too long for this system (at most 255 bytes a "
                            f"name, 4096 a path)") from None
        if exc.errno == errno.ENOTDIR:
            raise UserError(f"{label} is not allowed: a part of the path is not a folder") from None
        raise UserError(f"{label}: cannot write ({exc.strerror or exc})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise UserError(f"{label} is not allowed: it is a folder; give a file name")
    if st is not None and stat.S_ISFIFO(st.st_mode):
        try:
            os.close(os.open(text, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            raise UserError(f"{label} is not allowed: it is a FIFO (named pipe) that no process reads") from None
    parent = os.path.dirname(os.path.abspath(text)) or "/"
    if not os.path.isdir(parent):
        raise UserError(f"{label} is not allowed: the folder {file_label(os.path.dirname(text) or '.')!r} does "
                        f"not exist")
    if len(os.path.basename(text).encode("utf-8", "surrogateescape")) > 255:
        raise UserError(f"{label} is not allowed: file name too long for this system (at most 255 bytes a name)")
    return text
