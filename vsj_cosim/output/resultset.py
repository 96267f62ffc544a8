"""A result set: every file of one run (or sweep) is written into a temporary sibling of the output folder,
which is then swapped in as a whole. After a kill at any moment the output folder holds either the complete
previous set or the complete new one, never a mix; what a killed run leaves is a hidden sibling
`.<name>.tmp-<pid>-*` that the next run into the same folder removes.

Every path handed out is resolved and checked to stay inside the set (a sweep label `..` or a figure name
with `/` cannot write elsewhere), and no two files of a set share a name. Folders and files follow the
user's umask.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import errno
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

from ..errors import ScenarioError
from .atomic import umask

# The manifest every result set carries: the name of each file in it, written when the set is committed. Only a
# folder whose files are exactly those its manifest lists (a folder this tool wrote and nobody added to since), or
# an empty one, is ever replaced: a file name alone (metrics.json) proves nothing. Names only, no sizes or hashes:
# two runs of the same scenario still write identical sets.
MANIFEST = "vsj-cosim-manifest.json"
_MANIFEST_FORMAT = 1
_SAFE = re.compile(r"[^A-Za-z0-9.+-]+")
_RENAME_EXCHANGE = 2  # linux/fs.h


def follow_umask(path: Path, directory: bool = False) -> None:
    """mkstemp/mkdtemp create 0600/0700 whatever the umask: give `path` the mode an ordinary create would."""
    os.chmod(path, (0o777 if directory else 0o666) & ~umask())


def safe_name(text: str, fallback: str = "run") -> str:
    """One path component from free text: letters, digits and `.+-`, runs of anything else as `_`, never
    starting with a dot (no `.`, `..` or hidden names), at most 100 characters."""
    name = _SAFE.sub("_", text).strip("_.")[:100].rstrip("_.")
    return name or fallback


def unique_names(names: list[str], taken: set[str] | frozenset[str] = frozenset()) -> list[str]:
    """The names made unique (a clash, also with `taken`, gets a suffix _2, _3, ... before the extension)."""
    out: list[str] = []
    used = set(taken)
    for name in names:
        stem, dot, ext = name.rpartition(".") if "." in name.lstrip(".") else (name, "", "")
        candidate, n = name, 2
        while candidate.lower() in used:
            candidate = f"{stem}_{n}{dot}{ext}" if dot else f"{name}_{n}"
            n += 1
        used.add(candidate.lower())
        out.append(candidate)
    return out


def _contents(folder: Path) -> tuple[list[str], list[str]]:
    """(plain files, anything else: links, devices...) below `folder` as relative POSIX paths, sorted; the
    manifest itself left out."""
    files, other = [], []
    for root, dirs, names in os.walk(folder):
        base = Path(root)
        for name in names + [d for d in dirs if (base / d).is_symlink()]:
            path = base / name
            rel = path.relative_to(folder).as_posix()
            if rel != MANIFEST:
                (files if path.is_file() and not path.is_symlink() else other).append(rel)
        dirs[:] = [d for d in dirs if not (base / d).is_symlink()]
    return sorted(files), sorted(other)


def write_manifest(folder: Path) -> None:
    """Record what the set holds (called on the staging folder just before it is swapped in)."""
    data = {"tool": "vsj-cosim", "format": _MANIFEST_FORMAT, "files": _contents(folder)[0]}
    (folder / MANIFEST).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    follow_umask(folder / MANIFEST)


def not_ours(folder: Path) -> str | None:
    """Why `folder` (non-empty) is not a result set this tool wrote, or None when it is one, as it was written."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        listed = data["files"] if data.get("tool") == "vsj-cosim" else None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        listed = None
    if not isinstance(listed, list):
        return f"it has no valid {MANIFEST} (the list of files vsj-cosim wrote there)"
    files, other = _contents(folder)
    extra = sorted(set(files) - set(map(str, listed))) + other
    if extra:
        return f"it holds files vsj-cosim did not write: {', '.join(extra[:5])}{' ...' if len(extra) > 5 else ''}"
    return None


def replaceable(folder: Path) -> bool:
    """Whether a result set may take `folder`'s place: it does not exist, or is an empty folder, or a result
    set this tool wrote, as it was written (not_ours)."""
    if not folder.exists():
        return True
    return folder.is_dir() and (not any(folder.iterdir()) or not_ours(folder) is None)


def check_output_folder(out: Path) -> Path:
    """The absolute output folder, checked before anything runs: not a file, not the current folder or one
    of its parents, not a non-empty folder that vsj-cosim did not write, and its parent writable.
    Raises ScenarioError (exit status 2), also for a path the system refuses (a link loop, a name too long)."""
    try:
        return _check_output_folder(out)
    except (OSError, RuntimeError) as exc:  # RuntimeError: pathlib's "Symlink loop"
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ScenarioError(None, "--out", f"{str(out)[:200]}: cannot be used as an output folder: {why}") from None


def _check_output_folder(out: Path) -> Path:
    if not str(out).strip():
        raise ScenarioError(None, "--out", "an empty path: name a folder, e.g. --out results/x")
    final = Path(os.path.abspath(out))
    if final.is_symlink():  # swap the folder it names, not the link
        final = final.resolve()
    if final.exists() and not final.is_dir():
        raise ScenarioError(None, "--out", f"{out} is a file, not a folder")
    cwd = Path.cwd().resolve()
    if final.resolve() == cwd or final.resolve() in cwd.parents:
        raise ScenarioError(None, "--out", f"{out} is the current folder or one of its parents; results replace "
                                           "their folder as a whole: name a sub-folder, e.g. --out results/x")
    why = not_ours(final) if final.is_dir() and any(final.iterdir()) else None
    if why:
        raise ScenarioError(None, "--out", f"{out} is not a result folder of vsj-cosim: {why}; results replace "
                                           "their folder as a whole, so nothing was written: name a new or empty "
                                           "folder (or remove this one yourself)")
    parent = final.parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ScenarioError(None, "--out", f"cannot write into {probe}: permission denied")
    return final


class ResultSet:
    """Collects the files of one result set in a hidden sibling folder; commit() swaps it in."""

    def __init__(self, out: Path):
        self.shown = Path(out)  # as the user gave it, for messages
        self.requested = self.shown  # --out, whatever divert() chose instead
        self.final = check_output_folder(out)
        parent = self.final.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(None, "--out", f"cannot create {parent}: {exc.strerror}") from None
        self._remove_leftovers()
        try:
            self.stage = Path(tempfile.mkdtemp(prefix=f".{self.final.name}.tmp-{os.getpid()}-", dir=parent))
        except OSError as exc:  # /proc, /sys, a read-only or full file system: os.access cannot tell
            raise ScenarioError(None, "--out", f"cannot create a folder in {parent}: {exc.strerror}") from None
        follow_umask(self.stage, directory=True)
        self.committed = False
        self._names: set[str] = set()

    def path(self, relative: str | Path) -> Path:
        """Where the set's file `relative` is written; refuses any path that leaves the set or is given twice."""
        rel = Path(relative)
        target = (self.stage / rel).resolve()
        if rel.is_absolute() or ".." in rel.parts or not target.is_relative_to(self.stage.resolve()) \
                or target == self.stage.resolve():
            raise ValueError(f"{relative!s}: not a path inside the output folder")
        key = rel.as_posix().lower()
        if key in self._names:
            raise ValueError(f"{relative!s}: written twice into one result set")
        self._names.add(key)
        target.parent.mkdir(parents=True, exist_ok=True)
        for folder in [target.parent, *target.parent.parents]:
            if folder == self.stage.resolve():
                break
            follow_umask(folder, directory=True)
        return target

    def commit(self) -> Path:
        """Swap the new set in for the old one (atomically where the file system allows); returns the folder."""
        write_manifest(self.stage)
        if self.final.exists():
            try:
                _exchange(self.stage, self.final)
            except OSError:
                # no atomic exchange here (e.g. an old kernel or a network file system): two renames; a kill
                # between them leaves the old set under .<name>.old-<pid>, which the next run puts back
                old = self.final.with_name(f".{self.final.name}.old-{os.getpid()}")
                os.rename(self.final, old)
                os.rename(self.stage, self.final)
                shutil.rmtree(old, ignore_errors=True)
            else:
                shutil.rmtree(self.stage, ignore_errors=True)  # the old set, now under the staging name
        else:
            os.rename(self.stage, self.final)
        self.committed = True
        _sync_folder(self.final.parent)
        return self.final

    def divert(self, suffix: str) -> None:
        """Commit into the sibling `<name><suffix>` instead (an interrupted run's partial rows: they must never
        replace a complete set). A sibling that is not a result folder of ours gets a numbered name instead."""
        for n in range(1, 1000):
            tail = suffix if n == 1 else f"{suffix}-{n}"
            candidate = self.final.with_name(self.final.name + tail)
            if replaceable(candidate):
                self.final, self.shown = candidate, self.shown.with_name(self.shown.name + tail)
                return
        raise ScenarioError(None, "--out", f"no free name {self.final.name}{suffix}-N beside {self.final}")

    def discard(self) -> None:
        if not self.committed:
            shutil.rmtree(self.stage, ignore_errors=True)

    def _remove_leftovers(self) -> None:
        """Staging folders of runs into the same folder that were killed (their process is gone); an old set
        left aside by a fallback swap that was killed halfway goes back in place."""
        if not self.final.exists():
            for old in self.final.parent.glob(f".{glob_escape(self.final.name)}.old-*"):
                pid = old.name.rsplit("-", 1)[-1]
                if pid.isdigit() and not _alive(int(pid)):
                    os.rename(old, self.final)
                    break
        for leftover in self.final.parent.glob(f".{glob_escape(self.final.name)}.tmp-*"):
            pid = leftover.name[len(self.final.name) + 6:].split("-", 1)[0]
            if pid.isdigit() and not _alive(int(pid)):
                shutil.rmtree(leftover, ignore_errors=True)


def _sync_folder(folder: Path) -> None:
    """Make the renames durable (the files themselves were fsynced when written)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def glob_escape(name: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", name)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _exchange(a: Path, b: Path) -> None:
    """renameat2(RENAME_EXCHANGE): swap two paths in one step (Linux >= 3.15 on local file systems)."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        raise OSError(errno.ENOSYS, "renameat2 is not available")
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))
