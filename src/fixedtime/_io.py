"""File output shared by every command and study.

* :func:`atomic_path`: write to a temporary file in the same folder, then
  rename, so an interrupted command never leaves a truncated file behind. The
  temporary files carry the prefix :data:`TEMP_PREFIX`, so a run killed before
  it could delete one leaves a file that :func:`remove_stale_temporaries`
  recognises and removes at the next run.
* :func:`check_output`: the one check of an output path (a file or a folder),
  done by every command before any computation.
* :func:`begin_output` / :func:`finish_output`: a study's results folder is
  marked incomplete (an ``INCOMPLETE`` file) while it is written, and gets a
  ``MANIFEST.json`` (every file with its size and SHA-256, plus the settings)
  written last.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import tempfile
import time
from pathlib import Path

#: prefix of every temporary file written by :func:`atomic_path`
TEMP_PREFIX = ".fixedtime-tmp-"
#: present in a results folder while a study writes it (removed by finish_output)
INCOMPLETE_NAME = "INCOMPLETE"
#: written last into a complete results folder
MANIFEST_NAME = "MANIFEST.json"


class OutputPathError(ValueError):
    """An output path that cannot be used (a ValueError: the CLI reports it, exit code 2)."""


@contextlib.contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path next to ``path``; on success rename it onto
    ``path``, on any exception delete it and re-raise."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"output folder {str(folder)!r} does not exist")
    # temporaries of this same file left by a write that was killed (not by one still running)
    _remove_old(folder.glob(f"{TEMP_PREFIX}{glob_escape(path.name)}.*"), older_than=60.0)
    fd, tmp = _mkstemp(path, suffix or path.suffix or ".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates 0600; give the file the permissions a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_paths(paths):
    """Several files written all or nothing: yield one temporary path per path (as
    :func:`atomic_path`); once the body has written every one, check that each target
    can take a file (not an existing folder), then rename them all into place. An
    exception deletes every temporary file and writes none of the targets."""
    paths = [Path(p) for p in paths]
    with contextlib.ExitStack() as stack:
        tmps = [stack.enter_context(_temporary(p)) for p in paths]
        yield tmps
        for p in paths:
            _check_target(p)
        for tmp, p in zip(tmps, paths):
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, p)


@contextlib.contextmanager
def _temporary(path):
    """A temporary file next to ``path``, deleted on exit if it is still there."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"output folder {str(folder)!r} does not exist")
    _remove_old(folder.glob(f"{TEMP_PREFIX}{glob_escape(path.name)}.*"), older_than=60.0)
    fd, tmp = _mkstemp(path, path.suffix or ".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _check_target(path: Path):
    if path.is_dir():
        raise OutputPathError(f"{str(path)!r} is an existing folder, so the file of that name cannot be written; "
                              "nothing was written (move the folder away)")
    if path.exists() and not path.is_file():
        raise OutputPathError(f"{str(path)!r} exists and is not a regular file; nothing was written")


#: prefix of the staging folder of :func:`staged_folder`
STAGE_PREFIX = TEMP_PREFIX + "stage-"


@contextlib.contextmanager
def staged_folder(folder):
    """Write a set of files into ``folder`` all or nothing: yield an empty staging
    folder on the same file system; once the body has written every file there, check
    each target name (none may be an existing folder), then move the files into place:
    a ``folder`` that did not exist is the staging folder renamed, in one step; in an
    existing one each file is renamed over its namesake (files of other names stay). An
    exception (or a kill) leaves ``folder`` as it was: only the staging folder, whose
    name starts with :data:`TEMP_PREFIX`, is removed (a killed run's, at the next run)."""
    import shutil

    folder = Path(folder)
    existed = folder.is_dir()
    if folder.exists() and not existed:
        raise OutputPathError(f"{str(folder)!r} is an existing file, but a folder is expected")
    home = folder if existed else (folder.parent if str(folder.parent) else Path("."))
    home.mkdir(parents=True, exist_ok=True)
    now = time.time()
    for old in home.glob(f"{STAGE_PREFIX}*"):  # left by a killed run
        with contextlib.suppress(OSError):
            if old.is_dir() and now - old.stat().st_mtime >= 60.0:
                shutil.rmtree(old)
    stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{folder.name}.", dir=home))
    try:
        yield stage
        names = sorted(p.name for p in stage.iterdir())
        if not existed and not folder.exists():
            os.chmod(stage, 0o777 & ~_umask())
            os.rename(stage, folder)
            return
        for name in names:
            _check_target(folder / name)
        for name in names:
            os.replace(stage / name, folder / name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _mkstemp(path: Path, suffix: str):
    """The temporary file of ``path``; an error names ``path`` (what the caller asked to
    write), not the temporary name the user never gave."""
    folder = path.parent if str(path.parent) else Path(".")
    try:
        return tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{path.name}.", suffix=suffix, dir=folder)
    except OSError as exc:
        raise type(exc)(exc.errno, f"cannot write {str(path)!r}: {exc.strerror or exc}", str(path)) from None


def glob_escape(name: str) -> str:
    import glob

    return glob.escape(name)


def _remove_old(paths, *, older_than: float) -> list:
    now = time.time()
    removed = []
    for f in paths:
        try:
            if f.is_file() and now - f.stat().st_mtime >= older_than:
                f.unlink()
                removed.append(f)
        except OSError:
            pass
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text: str):
    with atomic_path(path) as tmp:
        tmp.write_text(text)


# ---- the output-path check ------------------------------------------------------------------
def _why_not_writable(folder: Path) -> str | None:
    """None if files can be created in the existing folder ``folder``, else the reason."""
    try:
        fd, probe = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}probe.", dir=folder)
    except OSError as exc:
        if exc.errno in (errno.EACCES, errno.EPERM):
            return "permission denied"
        if exc.errno == errno.EROFS:
            return "read-only file system"
        if exc.errno == errno.ENOENT:
            # the folder exists but refuses new entries (e.g. /proc, /sys)
            return "this folder does not accept new files (a virtual or special file system)"
        return exc.strerror or str(exc)
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return None


def _path_text(path, what, error=ValueError) -> str:
    """``path`` (str, bytes or os.PathLike) as text: not empty, no NUL character; a
    TypeError or ``error`` naming ``what`` otherwise."""
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{what} must be a path, got {type(path).__name__}")
    text = os.fspath(path)
    if text.strip() == "":
        raise error(f"{what}: the path is empty")
    if "\x00" in text:
        raise error(f"{what} {text!r}: a path cannot contain a NUL character")
    return text


def input_path(path, what="path") -> Path:
    """A path the caller reads, as a :class:`Path` (``Path("")`` would silently be the
    current folder: an empty path is an error). ``what`` names it in the errors."""
    return Path(_path_text(path, what))


def check_output(path, *, kind="file", flag="--out", create=False, suffixes=None) -> Path:
    """Check an output path before any work and return it as a :class:`Path`.

    ``kind="file"``: ``path`` must not be an existing folder nor end with a
    slash (which names a folder), its folder must exist and accept new files,
    and an existing file must be writable. ``suffixes``: a mapping of the
    suffixes the writer chooses its format by (".npz", ".csv") to what each
    holds; a file name ending otherwise (or with none) is refused, since it
    would hold bytes of another format than its name says. ``kind="dir"``: ``path`` must not be
    an existing file; it may not exist yet (it is created when written, or now
    with ``create=True``) but its nearest existing parent must be a folder that
    accepts new entries. Errors are :class:`OutputPathError` (a ValueError)
    naming ``flag``, the path and the problem; nothing is left on disk.
    """
    if kind not in ("file", "dir"):
        raise ValueError(f"kind must be 'file' or 'dir', got {kind!r}")
    text = _path_text(path, flag, OutputPathError)
    p = Path(text)

    def fail(problem):
        raise OutputPathError(f"{flag} {text!r}: {problem}")

    if kind == "file":
        if text.endswith(("/", os.sep)):
            fail("ends with a slash, so it names a folder, but a file is expected (give a file name)")
        if p.is_dir():
            fail("is an existing folder, but a file is expected (give a file name inside it)")
        if p.exists() and not p.is_file():
            fail("exists and is not a regular file")
        if suffixes and p.suffix.lower() not in suffixes:
            what = f"the suffix {p.suffix!r}" if p.suffix else "no suffix"
            allowed = "; ".join(f"{k} ({v})" for k, v in suffixes.items())
            fail(f"has {what}, which names no format written here; the suffix chooses the format: {allowed}")
        folder = p.parent if str(p.parent) else Path(".")
        if not folder.exists():
            anc = folder
            while not anc.exists() and anc.parent != anc:
                anc = anc.parent
            if anc.exists() and not anc.is_dir():
                fail(f"{str(anc)!r} is a file, not a folder, so the output folder cannot exist")
            fail(f"its folder {str(folder)!r} does not exist")
        if not folder.is_dir():
            fail(f"{str(folder)!r} is not a folder")
        why = _why_not_writable(folder)
        if why:
            fail(f"cannot create files in {str(folder)!r}: {why}")
        if p.exists() and not os.access(p, os.W_OK):
            fail("the existing file is not writable: permission denied")
        return p
    # a folder
    if p.exists() and not p.is_dir():
        fail("is an existing file, but a folder is expected")
    anc = p
    while not anc.exists():
        if anc.parent == anc:
            break
        anc = anc.parent
    if not anc.is_dir():
        fail(f"cannot write to output folder: {str(anc)!r} is a file, so the folder cannot be created")
    why = _why_not_writable(anc)
    if why:
        fail(f"cannot write to output folder: cannot create files in {str(anc)!r}: {why}")
    if create:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            fail(f"cannot create the folder: {exc.strerror or exc}")
    return p


def ensure_writable_dir(path) -> Path:
    """Create ``path`` if needed and check that files can be written there,
    before any computation starts (see :func:`check_output`)."""
    return check_output(path, kind="dir", flag="output folder", create=True)


# ---- results folders: stale temporaries, INCOMPLETE marker, manifest ------------------------
def remove_stale_temporaries(folder, *, older_than=0.0) -> list[Path]:
    """Delete the temporary files an interrupted :func:`atomic_path` left in
    ``folder`` and its subfolders (names starting with :data:`TEMP_PREFIX`,
    at least ``older_than`` seconds old); returns what was removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return _remove_old(folder.rglob(f"{TEMP_PREFIX}*"), older_than=older_than)


def begin_output(folder) -> Path:
    """Start writing a results folder: create it, remove stale temporaries of
    an earlier interrupted run, mark it ``INCOMPLETE`` and drop its old
    manifest (so a folder without a manifest, or with the marker, is never
    mistaken for a finished one)."""
    folder = ensure_writable_dir(folder)
    remove_stale_temporaries(folder)
    with contextlib.suppress(FileNotFoundError):
        (folder / MANIFEST_NAME).unlink()
    write_text(folder / INCOMPLETE_NAME,
               "This folder is being written (or its run was interrupted); its files may mix runs.\n"
               f"{MANIFEST_NAME} is written last, when every file is complete.\n")
    return folder


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def finish_output(folder, *, settings=None, command=None, files=None) -> Path:
    """Write ``MANIFEST.json`` last (every file of ``folder``, or the given
    ``files``, with its size and SHA-256; the ``settings`` and ``command``) and
    remove the ``INCOMPLETE`` marker. Files left from an earlier run that this
    run did not write are listed under ``"stale"`` when ``files`` is given."""
    import sys

    version = getattr(sys.modules.get(__package__), "__version__", None)
    folder = Path(folder)
    remove_stale_temporaries(folder)
    every = sorted(p for p in folder.rglob("*") if p.is_file()
                   and p.name not in (MANIFEST_NAME, INCOMPLETE_NAME) and not p.name.startswith(TEMP_PREFIX))
    if files is None:
        listed = every
        stale = []
    else:
        # paths as the writers give them (out / name); a bare name is taken inside the folder
        listed = sorted({Path(f) if Path(f).exists() or Path(f).is_absolute() else folder / f for f in files})
        keep = {p.resolve() for p in listed}
        stale = [p for p in every if p.resolve() not in keep]
    entries = []
    for p in listed:
        if p.is_file():
            entries.append({"path": p.resolve().relative_to(folder.resolve()).as_posix(), "bytes": p.stat().st_size,
                            "sha256": _sha256(p)})
    manifest = {"fixedtime": version, "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "command": command, "settings": _plain(settings or {}), "files": entries}
    if stale:
        manifest["stale"] = [p.relative_to(folder).as_posix() for p in stale]
    write_text(folder / MANIFEST_NAME, json.dumps(manifest, indent=1, default=str) + "\n")
    with contextlib.suppress(FileNotFoundError):
        (folder / INCOMPLETE_NAME).unlink()
    return folder / MANIFEST_NAME


def _plain(o):
    """Settings as strict JSON values (numpy -> Python, inf -> "inf", nan -> None)."""
    import math

    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if hasattr(o, "tolist"):
        return _plain(o.tolist())
    if isinstance(o, float):
        return None if math.isnan(o) else ("inf" if o == math.inf else "-inf" if o == -math.inf else o)
    if o is None or isinstance(o, (bool, int, str)):
        return o
    return str(o)


def verify_manifest(folder) -> list[str]:
    """Problems of a results folder against its manifest ([] when consistent)."""
    folder = Path(folder)
    mf = folder / MANIFEST_NAME
    if (folder / INCOMPLETE_NAME).exists():
        return [f"{folder}: marked {INCOMPLETE_NAME}"]
    if not mf.is_file():
        return [f"{folder}: no {MANIFEST_NAME}"]
    problems = []
    for e in json.loads(mf.read_text())["files"]:
        p = folder / e["path"]
        if not p.is_file():
            problems.append(f"{e['path']}: missing")
        elif p.stat().st_size != e["bytes"] or _sha256(p) != e["sha256"]:
            problems.append(f"{e['path']}: size or hash differs from the manifest")
    return problems


@contextlib.contextmanager
def writing_folder(folder, *, settings=None, command=None):
    """The write step of a study: ``with writing_folder(out, settings=...) as files:``
    marks ``out`` incomplete (:func:`begin_output`), lets the body write and
    append the paths it wrote to ``files``, and on success writes the
    manifest last (:func:`finish_output`). An exception or a kill leaves the
    ``INCOMPLETE`` marker and no manifest."""
    folder = begin_output(folder)
    files: list = []
    yield files
    finish_output(folder, settings=settings, command=command, files=files or None)
