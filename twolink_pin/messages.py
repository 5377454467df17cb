"""The one formatter of user text inside messages: always one printable line.

A user's text (a TOML key, a path, a joint name, a label, a command-line
argument) may hold control characters (a newline, ``ESC`` that starts a
terminal escape sequence), format characters, line separators, or the
surrogates that stand for bytes of an argument that are not UTF-8. Echoed
raw, a newline splits the one-line error in two, and ``ESC [31m`` recolours
the user's terminal. :func:`printable` writes each such character as its
Python escape (``\\n``, ``\\x1b``, ``\\udcff``), so a message is one line of
printable text; :func:`shown` quotes a value for a message the same way.

Every error of the package passes through :func:`printable`
(:class:`twolink_pin.exceptions.TwoLinkPinError` formats its text with it),
and so does every line the command line writes on stderr: one formatter,
whichever way the text came in.
"""

from __future__ import annotations

from typing import Any

#: Longest quoted text before it is cut in the middle (a message stays short).
MAX_SHOWN: int = 80


def _escaped(char: str) -> str:
    return char if char.isprintable() else repr(char)[1:-1]


def printable(text: Any) -> str:
    """``text`` (``str()`` of it) with every non-printable character escaped.

    Characters that :meth:`str.isprintable` accepts (letters of any script,
    digits, punctuation, the space) are kept; the others (``\\n``, ``\\t``,
    ``\\x1b``, ``\\u2028``, ``\\x00``, surrogates ``\\udcff``) are written as
    their Python escape, so the result is one line that a terminal shows as is.
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(_escaped(c) for c in text)


def shown(value: Any, limit: int = MAX_SHOWN) -> str:
    """``value`` quoted for a message: ``repr`` of a string (escapes included), cut in the
    middle beyond ``limit`` characters with the length said; other values :func:`printable`."""
    if not isinstance(value, str):
        return printable(value)
    if len(value) <= limit:
        return repr(value)
    head, tail = value[: limit // 2], value[-(limit // 4) :]
    return f"{head!r}...{tail!r} ({len(value)} characters)"


def printable_utf8(text: str) -> bool:
    """Whether ``text`` is printable and encodes as UTF-8 (no surrogate from undecodable bytes)."""
    if not text.isprintable():
        return False
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


__all__ = ["MAX_SHOWN", "printable", "printable_utf8", "shown"]
