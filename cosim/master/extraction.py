"""Extract each FMU file once for many runs: the extracted folders a run passes to the master as ``unpacked=``.

Unzipping is most of a short run's time with native FMUs (about 0.3 s for the car's three FMUs against 15 ms of
stepping): a comparison or a sweep worker that runs the same FMUs many times extracts them once.  A folder is
keyed by the file's path, modification time and size, so a rebuilt FMU is extracted again.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Iterable

from fmpy import extract

__all__ = ["ExtractedFmus"]


class ExtractedFmus:
    """Extracted folders of FMU files, one per file version, under ``root``.

    Parameters
    ----------
    root
        The folder that holds the extractions; the caller removes it (e.g. a ``TemporaryDirectory``).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self._folders: dict[str, tuple[tuple[int, int], Path]] = {}

    def folder(self, fmu: str | Path) -> Path:
        """The extracted folder of ``fmu``, extracting it on first use (or after it changed)."""
        path = Path(fmu).resolve()
        st = path.stat()
        stamp = (st.st_mtime_ns, st.st_size)
        known = self._folders.get(str(path))
        if known is not None and known[0] == stamp:
            return known[1]
        if known is not None:
            shutil.rmtree(known[1], ignore_errors=True)
        self.root.mkdir(parents=True, exist_ok=True)
        target = Path(tempfile.mkdtemp(prefix=f"{path.stem}-", dir=self.root))
        extract(str(path), unzipdir=str(target))
        self._folders[str(path)] = (stamp, target)
        return target

    def folders(self, fmus: Iterable[str | Path]) -> dict[str, Path]:
        """Extracted folders of ``fmus`` by FMU path (the master's ``unpacked=`` mapping)."""
        return {str(f): self.folder(f) for f in fmus}

    def __len__(self) -> int:
        return len(self._folders)
