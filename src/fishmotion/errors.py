"""The one error type users see: bad input, reported as one line and exit status 2 by the CLI; and the reading of
a user's text file (a scenario, a gestures file) with such errors."""

import os
import re
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

_AS_FLAGS = ContextVar("fishmotion_as_flags", default=False)


class FishmotionError(ValueError):
    """Bad input from the user (unknown name, value out of range, malformed file).

    The message is one line that names the offending input; the CLI prints it and exits 2.
    """


class FishmotionNote(UserWarning):
    """Something the user may not expect of a run that did what was asked (a clip that ends before its motion
    does); the CLI prints it as a "note:" line."""


def printable(text: str) -> str:
    """text as it may stand in a one-line message: as it is, or with its newlines and other unprintable
    characters escaped (a TOML key or a file name may hold them)."""
    return text if text.isprintable() else text.encode("unicode_escape").decode("ascii")


def option(name: str) -> str:
    """A parameter named as its user gave it: ``--name`` where the command line runs (`as_flags`), else ``name``
    (a Python caller passed ``seconds=``, not ``--seconds``)."""
    return f"--{name}" if _AS_FLAGS.get() else name


def flag_hint(name: str) -> str:
    """" (--name)" after a remedy where the command line runs ("fewer fish (--fish)"), else nothing."""
    return f" (--{name})" if _AS_FLAGS.get() else ""


@contextmanager
def as_flags():
    """Inside, `option` names parameters as the command line's flags."""
    token = _AS_FLAGS.set(True)
    try:
        yield
    finally:
        _AS_FLAGS.reset(token)


def read_user_text(path, what: str) -> str:
    """The text of a user's UTF-8 file (TOML is UTF-8 whatever the locale; a byte-order mark, as some Windows editors
    write, is dropped), or a FishmotionError naming it as ``what`` ("scenario bad.toml")."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise FishmotionError(f"{what}: cannot read ({exc.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FishmotionError(f"{what}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") \
            from None


def write_error(path, exc: OSError) -> FishmotionError:
    """The one line for an OSError while writing ``path`` (a full disk, a folder that refuses it): the file asked
    for and the system's reason, not errno or a temporary file's name."""
    errno = exc.errno
    if errno is None:  # pyarrow's: "Error writing bytes to file. Detail: [errno 28] No space left on device"
        found = re.search(r"\[errno (\d+)\]", str(exc))
        errno = int(found.group(1)) if found else None
    reason = exc.strerror or (os.strerror(errno) if errno else str(exc))
    return FishmotionError(f"cannot write {str(path)!r}: {reason}")
