"""Results folders: files written whole or not at all, and one run per folder.

**Atomic writes.** ``atomic_path(path)`` hands out a temporary name in the same folder
(``.NAME.PID.partial.EXT``, hidden, the same extension so that writers which append one,
like ``numpy.savez``, keep it) and renames it onto ``path`` with ``os.replace`` once the
writer returns; a writer that raises, or a process that dies, leaves ``path`` as it was
(old or absent) and never half-written. ``os.replace`` is atomic within one file system,
which the same folder guarantees. ``write_json_atomic`` and ``write_text_atomic`` are the
two writers every ``summary.json``, ``bench.json`` and ``runs.csv`` goes through.

**One run per folder.** ``prepare_out_dir`` accepts a folder that does not exist yet or
is empty. A folder that holds files is refused unless ``overwrite`` is given, and then
only if a previous run left a ``manifest.json`` there (``write_manifest``: the command
line and every file the run wrote); the listed files are removed first, files nobody
listed stay (and the new run's manifest does not list them either). A folder with files
but no manifest (written by hand, by an older version, or by a run killed with SIGKILL)
is never cleared.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from aerial_manip.core.config import ConfigError

# The list of a run's files, written last into its folder.
MANIFEST_NAME = "manifest.json"


@contextlib.contextmanager
def atomic_path(path):
    """``with atomic_path(path) as tmp:`` write ``tmp`` (a Path); on a normal exit it
    replaces ``path`` in one step, on an exception it is removed and ``path`` untouched."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_atomic(path, text: str) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path, obj, *, default=None) -> Path:
    """Writes ``obj`` as indented JSON to ``path`` atomically (``default`` as for
    ``json.dumps``); returns the path."""
    return write_text_atomic(path, json.dumps(obj, indent=2, default=default) + "\n")


def prepare_out_dir(out, *, overwrite: bool = False, option: str = "--out", check_only: bool = False) -> Path:
    """Makes ``out`` ready for one run's results and returns it as a Path.

    Raises ConfigError naming ``option`` when ``out`` is a file, cannot be created or
    written, or already holds files (see the module docstring for ``overwrite``).
    ``check_only``: only the first two (a folder whose files are replaced by name).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{option}: {out} is an existing file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test.{os.getpid()}"
        probe.touch()
        probe.unlink()
    except OSError as error:
        raise ConfigError(f"{option}: cannot create or write the folder {out}: {error.strerror or error}") from None
    present = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if not p.is_dir())
    if not present or check_only:
        return out
    listed = _manifest_files(out, option)
    if not overwrite:
        what = "another run's results" if listed is not None else "files"
        raise ConfigError(
            f"{option}: {out} already holds {what} ({_sample(present)}); "
            "choose another folder"
            + (", or give --overwrite to replace them" if listed is not None else " or empty it")
        )
    if listed is None:
        raise ConfigError(
            f"{option}: {out} holds files that no run listed (no {MANIFEST_NAME}: "
            f"{_sample(present)}); --overwrite clears only a previous run's files: "
            "empty the folder or choose another"
        )
    for name in [*listed, MANIFEST_NAME]:
        target = (out / name).resolve()
        if out.resolve() not in target.parents:
            continue  # a manifest never names a file outside its folder; ignore one that does
        with contextlib.suppress(FileNotFoundError, IsADirectoryError):
            target.unlink()
    for folder in sorted((p for p in out.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):
            folder.rmdir()  # only the ones the removal emptied
    return out


def _manifest_files(out: Path, option: str) -> list[str] | None:
    """The files a previous run listed in ``out``'s manifest, or None without one."""
    path = out / MANIFEST_NAME
    if not path.is_file():
        return None
    try:
        files = json.loads(path.read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"{option}: {path} is not a manifest of aerial-manip (unreadable); empty the folder or choose another"
        ) from None
    if not (isinstance(files, list) and all(isinstance(f, str) for f in files)):
        raise ConfigError(f'{option}: {path}: "files" must be a list of names')
    return files


def folder_files(out) -> dict[str, int]:
    """Every file under ``out`` (but the manifest and partial files) -> its mtime, ns."""
    out = Path(out)
    return {
        p.relative_to(out).as_posix(): p.stat().st_mtime_ns
        for p in out.rglob("*")
        if not p.is_dir() and p.name != MANIFEST_NAME and ".partial" not in p.name
    }


def write_manifest(out, *, argv: list[str], status: str, before: dict[str, int] | None = None) -> Path:
    """Lists the run's files in ``out`` with the command line and how the run ended
    (``status``: "completed", "interrupted", "failed"), atomically. ``before``
    (folder_files when the run started): files it holds unchanged are someone else's
    (kept by --overwrite) and not listed, so a later --overwrite keeps them too."""
    out = Path(out)
    before = before or {}
    files = sorted(name for name, mtime in folder_files(out).items() if before.get(name) != mtime)
    return write_json_atomic(out / MANIFEST_NAME, dict(argv=list(argv), status=status, files=files))


def _sample(names: list[str], count: int = 3) -> str:
    head = ", ".join(names[:count])
    return head + (f" and {len(names) - count} more" if len(names) > count else "")


__all__ = [
    "MANIFEST_NAME",
    "atomic_path",
    "folder_files",
    "prepare_out_dir",
    "write_json_atomic",
    "write_manifest",
    "write_text_atomic",
]
