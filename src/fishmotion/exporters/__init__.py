"""Outputs, chosen by the file suffix (a registry: a new format is one module and one entry here).

Every exporter is a sink (``open(info)``, ``write(frame)``, ``close()``, ``abort()``) that writes to a temporary
file beside the target and renames it into place on ``close``, so an interrupted run leaves nothing half-written.
Modules are imported only when their suffix is asked for, so optional dependencies stay optional.
"""

from __future__ import annotations

import importlib
import inspect
import math
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import FishmotionError, flag_hint, write_error

# suffix -> (module, class, what it writes)
EXPORTERS = {
    ".csv": ("table", "CsvWriter", "kinematics table, CSV"),
    ".parquet": ("table", "ParquetWriter", "kinematics table, Parquet"),
    ".mp4": ("video", "Mp4Writer", "video, H.264 in MP4"),
    ".gif": ("video", "GifWriter", "animated GIF"),
    ".png": ("sheet", "SheetWriter", "sheet of five snapshots, PNG"),
    ".glb": ("gltf", "GlbWriter", "glTF 2.0 binary: skinned fish mesh, skeleton animation, tank"),
    ".usda": ("usd", "UsdWriter", "USD text (UsdSkel): skinned fish, skeleton animation; needs usd-core"),
    ".usdc": ("usd", "UsdWriter", "USD binary crate (UsdSkel), as .usda; needs usd-core"),
    ".usd": ("usd", "UsdWriter", "USD, written as a binary crate like .usdc; needs usd-core"),
}
VIDEO_SUFFIXES = tuple(s for s, (module, *_) in EXPORTERS.items() if module == "video")
PICTURE_SUFFIXES = VIDEO_SUFFIXES + tuple(s for s, (module, *_) in EXPORTERS.items() if module == "sheet")


def register(suffix: str, module: str, cls: str, what: str) -> None:
    EXPORTERS[suffix] = (module, cls, what)


def exporter_class(path: str | Path) -> type:
    """The sink class that writes ``path``, by its suffix; FishmotionError for an unknown suffix."""
    if not isinstance(path, (str, os.PathLike)):
        raise FishmotionError(f"the output must be a file's path (its suffix picks the format), got {path!r}")
    if not str(path):  # (Path("") is the working folder)
        raise FishmotionError("the output needs a file's name (its suffix picks the format), got ''")
    if Path(path).is_dir():
        raise FishmotionError(f"cannot write {str(path)!r}: it is a directory")
    suffix = Path(path).suffix.lower()
    if suffix not in EXPORTERS:
        choices = ", ".join(sorted(EXPORTERS))
        if not suffix:  # ".csv" alone is a hidden file's name, with no suffix
            raise FishmotionError(f"cannot write {str(path)!r}: the name has no suffix to pick a format by; name the "
                                  f"file, e.g. out.csv, with one of {choices}")
        raise FishmotionError(f"cannot write {str(path)!r}: unknown output suffix {suffix!r}; use {choices}")
    module, cls, _ = EXPORTERS[suffix]
    return getattr(importlib.import_module(f".{module}", __name__), cls)


def exporter_for(path: str | Path, **options):
    """A sink writing ``path``, by its suffix, made with ``options`` (a video's size, fps, camera, crf…; see each
    writer); FishmotionError for an unknown suffix or an option its writer does not take."""
    cls = exporter_class(path)
    takes = inspect.signature(cls).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in takes.values()):  # (a video checks its own)
        unknown = sorted(set(options) - set(takes))
        if unknown:
            raise FishmotionError(f"a {Path(path).suffix.lower()} writer ({cls.__name__}) takes no option "
                                  f"{unknown[0]!r}" + (f"; it takes {', '.join(sorted(set(takes) - {'path'}))}"
                                                       if len(takes) > 1 else ""))
    return cls(Path(path), **options)


def not_an_input(out, *inputs) -> None:
    """Refuse an output that is one of a run's input files (a scenario, a gestures file): the run would replace
    what it reads."""
    if out is None:
        return
    for given in inputs:
        if given is not None and Path(str(given)).is_file() and Path(out).exists() and \
                Path(out).samefile(str(given)):
            raise FishmotionError(f"cannot write {str(out)!r}: it is the input file {str(given)!r}; write elsewhere")


def available_memory() -> int | None:
    """Bytes of memory the system can give without swapping (Linux's MemAvailable), or None where it cannot say.
    It counts no swap (a machine that swaps may be refused a run it could finish) and knows no container's limit
    (there the check may let through a run that the limit ends)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_disk_room(sink, out, n_fish, n_frames) -> None:
    """Refuse, before the run, a table that cannot fit on its disk (a 100k-fish CSV takes ~235 MB a frame) and a
    file assembled in memory that cannot fit there (`least_memory`: a .glb or USD stage of large-100k for 10 s
    wanted ~12 GB): sink is the writer made for out (which refused a missing folder), n_frames the run's."""
    from ..species import N_POINTS

    ways = [f"fewer frames{flag_hint('fps')}", "fewer seconds"]
    if n_fish > 1:  # (a motion's one fish: no --fish to give)
        ways.insert(0, f"fewer fish{flag_hint('fish')}")
    suffix = Path(out).suffix.lower()
    animated = getattr(sink, "animated_bytes", None)
    size, most = animated(n_fish, n_frames) if animated is not None else (0, 0)
    if size > most:
        raise FishmotionError(
            f"cannot write {str(out)!r}: {n_fish} fish × {n_frames} frames, swimming, take at least "
            f"{size / 1e9:.3g} GB, past the {most:,} bytes a {suffix} file can hold; use {', '.join(ways)} or "
            ".parquet")
    in_memory, available = getattr(sink, "least_memory", None), available_memory()
    held = in_memory(n_fish, n_frames) if in_memory is not None else 0
    if available is not None and held > available:
        need_text, free_text = _sizes(held, available)
        raise FishmotionError(
            f"cannot write {str(out)!r}: a {suffix} file is assembled in memory at the end of the run, and "
            f"{n_fish} fish × {n_frames} frames take at least {need_text} of it, where {free_text} is available; "
            f"use {', '.join(ways)} or a .parquet table, written as the run goes")
    least = getattr(sink, "least_bytes", None)
    if least is None:
        return
    disk = shutil.disk_usage(Path(os.path.realpath(out)).parent)
    need, free = least(n_fish, n_frames), disk.free
    # (a disk of no blocks at all, /proc or /sys, holds no files: the write itself says why, not the disk's room)
    if need > free and disk.total > 0:
        need_text, free_text = _sizes(need, free)
        # for one fish Parquet is the bigger (155–163 bytes a row, CSV 96–134); from 2 fish on, the smaller
        if n_fish > 1 and suffix == ".csv":
            ways.insert(0, ".parquet (~7× smaller than .csv at 100 fish)")
        raise FishmotionError(
            f"cannot write {str(out)!r}: {n_fish} fish × {N_POINTS} points × {n_frames} frames take at least "
            f"{need_text}, and its disk has {free_text} free; use {', '.join(ways[:-1])} or {ways[-1]}")


_UNITS = ((1e12, "TB"), (1e9, "GB"), (1e6, "MB"), (1e3, "KB"))


def _size(n: int, figures: int) -> str:
    """n bytes in the largest unit it is at least one of, to that many significant figures (bytes: all of them)."""
    rounded = float(f"{n:.{figures}g}")  # the unit by the rounded size: 999,999 bytes is 1.00 MB, not 1000 KB
    for scale, unit in _UNITS:
        if rounded >= scale:
            decimals = max(0, figures - 1 - math.floor(math.log10(rounded / scale)))
            return f"{n / scale:.{decimals}f} {unit}"
    return f"{n} bytes"


def _sizes(need: int, free: int) -> tuple[str, str]:
    """need and free (need > free) as sizes, to 3 significant figures or as many more as it takes for the two to
    read apart (0.2 MB needed of 0.2 MB free said nothing)."""
    figures = 3
    while _size(need, figures) == _size(free, figures) and figures < 16:
        figures += 1
    return _size(need, figures), _size(free, figures)


def open_once(writer, path) -> None:
    """Called first in a writer's ``open``: FishmotionError where it has opened before (a writer writes one run;
    its file, thread or child are done with)."""
    if getattr(writer, "_opened", False):
        raise FishmotionError(f"cannot write {str(path)!r} again with the writer that wrote it: make a new one "
                              "(exporter_for) for each run")
    writer._opened = True


def _name_within(path: Path, more: int) -> str:
    """path's name, cut short enough that `more` characters and a dot added to it still make a name its folder
    takes (a legal name of 240 characters failed as "File name too long" through its temporary file's)."""
    try:
        most = os.pathconf(path.parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        most = 255
    name = path.name
    while name and len(os.fsencode(name)) + more + 1 > most:
        name = name[:-1]
    return name


class AtomicFile:
    """A temporary file beside ``path`` (made on first use of ``tmp``), renamed onto it by ``commit`` or removed by
    ``discard``; a symbolic link's target is written. Bad targets (a missing folder, a directory) are refused at
    construction, before any work."""

    def __init__(self, path: Path):
        # through a symbolic link to its target, as a shell's > writes (renamed onto the link, the file replaced it)
        self.path = Path(os.path.realpath(path)) if Path(path).is_symlink() else Path(path)  # (a loop: no raise)
        if self.path.parent.exists() and not self.path.parent.is_dir():
            raise FishmotionError(f"cannot write {str(path)!r}: {str(self.path.parent)!r} is a file, not a folder")
        if not self.path.parent.is_dir():
            raise FishmotionError(f"cannot write {str(path)!r}: folder {str(self.path.parent)!r} does not exist")
        if self.path.is_dir():
            raise FishmotionError(f"cannot write {str(path)!r}: it is a directory")
        self._tmp = None

    @property
    def tmp(self) -> Path:
        if self._tmp is None:
            suffix = ".part" + self.path.suffix
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{_name_within(self.path, len(suffix) + 10)}.", suffix=suffix,
                                           dir=self.path.parent)
            except OSError as exc:  # a read-only folder: name the file asked for, not the temporary one
                raise write_error(self.path, exc) from None
            os.close(fd)
            self._tmp = Path(tmp)
        return self._tmp

    def commit(self) -> None:
        if self._tmp is None:  # (nothing was written: not a file to put in place)
            raise FishmotionError(f"cannot write {str(self.path)!r}: nothing was written to it")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)  # mkstemp makes files private; outputs get the usual permissions
        os.replace(self._tmp, self.path)
        self._tmp = None

    def discard(self) -> None:
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
            self._tmp = None
