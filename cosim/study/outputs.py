"""Where a command writes: the output folder checked before any simulation, run folders derived from sanitised
names and proven to stay inside it, and the files of an earlier run cleared before a new one is written.

Nothing is written outside the folder the user named: :func:`run_folder` turns a scenario's ``name`` (from a file
the user may not have written) into one path component and checks that the result resolves inside ``--out``.
"""
from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

from cosim.master.errors import ConfigurationError

__all__ = ["prepare_output_folder", "prepare_output_file", "safe_name", "run_folder", "clear_run_files",
           "RUN_FILES"]

#: what a run writes into its folder (and a new run replaces)
RUN_FILES = ("result.csv", "result.csv.partial", "metrics.json", "report.md", "figures")


def prepare_output_folder(path: Path, option: str = "--out") -> Path:
    """Check, before anything runs, that ``path`` is or can become a folder we may write into; nothing is
    created here (the run creates it when it writes), so a command refused afterwards leaves no trace.

    Raises
    ------
    ConfigurationError
        It names an existing file, or neither it nor its nearest existing parent is a writable folder.
    """
    if path.exists() and not path.is_dir():
        raise ConfigurationError(f"{option} {path}: is a file, not a folder")
    existing = path
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigurationError(f"{option} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigurationError(f"{option} {path}: cannot write into {existing} (permission denied)")
    return path


def prepare_output_file(path: Path, option: str = "OUT") -> Path:
    """Check that ``path`` can be written as a file (its folder exists or can be made, and is writable)."""
    if path.is_dir():
        raise ConfigurationError(f"{option} {path}: is a folder, not a file")
    prepare_output_folder(path.parent if str(path.parent) else Path("."), f"{option} folder")
    return path


def safe_name(name: str, fallback: str = "run") -> str:
    """One file-name component made of ``name``: letters, digits, ``._-``; no leading dot; at most 80 characters."""
    text = re.sub(r"[^A-Za-z0-9._-]+", "_", name).lstrip(".")[:80]
    return text or fallback


def run_folder(out: Path, *names: str) -> Path:
    """``out/<safe name>/<safe name>...``, proven to resolve inside ``out``.

    Raises
    ------
    ConfigurationError
        The path would leave ``out`` (cannot happen with sanitised names; checked anyway).
    """
    folder = out.joinpath(*(safe_name(n) for n in names))
    root = out.resolve()
    if os.path.commonpath([root, folder.resolve()]) != str(root):
        raise ConfigurationError(f"{folder} would be outside --out {out}")
    return folder


def clear_run_files(folder: Path) -> None:
    """Remove what an earlier run wrote into ``folder`` (only :data:`RUN_FILES`), so that no stale report or
    figure outlives a new run that fails early."""
    for name in RUN_FILES:
        target = folder / name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target, ignore_errors=True)
        elif target.exists() or target.is_symlink():
            target.unlink()
