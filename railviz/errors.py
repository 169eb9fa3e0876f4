"""Errors a user can cause, and how their messages show what the user gave.

The CLI turns a :class:`UserError` into a one-line message and exit code 2.  A message echoes the
user's value through :func:`shown` (cut to :data:`MAX_SHOWN` characters: a million-element array
or a 300-character path stays a short line) and numbers through :func:`number_text` (as many
digits as it takes to tell the value from a bound it is compared with).
"""
from __future__ import annotations

import difflib
import reprlib

MAX_SHOWN = 120           # characters of a user's value echoed in a message


class UserError(ValueError):
    """Base class: a bad input the user can fix; the message says what and how."""


class ScenarioError(UserError):
    """A scenario file or override is invalid (names the file, key, value and what is allowed)."""


class SimulationError(UserError):
    """A run diverged or cannot be set up with these values."""


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = MAX_SHOWN
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlong = 40


def cut(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` itself if at most ``limit`` characters, else its head and tail around
    ``...(N characters)...``."""
    text = str(text)
    if len(text) <= limit:
        return text
    keep = max(limit - 24, 8)
    return f"{text[:keep // 2 + keep % 2]}...({len(text):,} characters)...{text[-(keep // 2):]}"


def shown(value, limit: int = MAX_SHOWN) -> str:
    """The repr of a user's ``value`` for a message, at most about ``limit`` characters (long
    strings, containers and numbers are cut; a float keeps every digit)."""
    try:
        text = _REPR.repr(value)
    except Exception:                    # a repr that fails: say what it is
        text = f"<{type(value).__name__}>"
    return cut(text, limit)


def accepted_names(name, allowed, aliases=None, rest: str = "", limit: int = 200, describe=None) -> str:
    """What to write instead of an unknown ``name``, for the end of a one-line message: the closest
    of ``allowed`` (:func:`difflib.get_close_matches`, case-insensitive; ``aliases`` maps other
    spellings, such as a setting's long name, to the accepted name they stand for) and the full
    list if it is at most ``limit`` characters, else ``rest`` (where to find them); ``describe``
    (accepted name -> a few words) follows a suggestion in brackets.  Plain text:
    ``"did you mean kp? accepted: V, kp, kb"`` ('' if there is nothing to say)."""
    allowed = [str(a) for a in allowed]
    aliases = {str(k): str(v) for k, v in (aliases or {}).items()}
    spellings = {a.lower(): a for a in allowed} | {k.lower(): v for k, v in aliases.items()}
    text = str(name).strip().lower()[:80]          # (a 70,000-character name is not compared whole)
    hits = [text] if text in spellings else difflib.get_close_matches(text, list(spellings), n=6, cutoff=0.6)
    close = list(dict.fromkeys(spellings[h] for h in hits))[:3]
    close = [f"{c} ({(describe or {})[c]})" if c in (describe or {}) else c for c in close]
    parts = [f"did you mean {' or '.join(close)}?"] if close else []
    full = ", ".join(allowed)
    if len(full) <= limit:
        parts.append(f"accepted: {full}")
    elif rest:
        parts.append(rest)
    return " ".join(parts)


def number_text(x, bounds=()) -> str:
    """``x`` in the ``%g`` form with as few significant digits (6 at least) as keep it on the same
    side of every one of ``bounds`` (``0.001000001`` against 0.001, never ``0.001``: a message must
    not contradict itself); without bounds, ``%g`` when that is the same number, else every digit."""
    try:
        f = float(x)
    except (TypeError, ValueError, OverflowError):
        return shown(x)
    if isinstance(x, int) and not isinstance(x, bool) and float(f"{f:g}") != x:
        return cut(str(x), 60)                       # a whole number, digit for digit
    if f != f or f in (float("inf"), float("-inf")):
        return f"{f:g}"
    marks = [float(b) for b in bounds if b is not None]

    def side(v, b):
        return (v > b) - (v < b)
    for digits in range(6, 18):
        text = f"{f:.{digits}g}"
        v = float(text)
        if (v == f) if not marks else all(side(v, b) == side(f, b) for b in marks):
            return text
    return repr(f)
