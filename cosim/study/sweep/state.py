"""``sweep.json``: the arguments a sweep was started with, and the check that ``--resume`` continues *that* sweep.

The file holds the normalised arguments (scenarios, controllers, grid, ranges, samples, seed, step, stop time,
algorithm), a digest of each scenario's text and of each FMU file, the number of runs and whether the sweep has
completed.  ``--resume`` recomputes the same document from its own arguments and refuses, naming the first
difference, unless they match; the execution options (``--workers``, ``--scheduler``) may differ.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from cosim.master.errors import ConfigurationError

__all__ = ["STATE_NAME", "SweepArguments", "write_state", "read_state", "check_resume"]

STATE_NAME = "sweep.json"
FORMAT = "cosim-sweep/1"

#: the option each argument comes from, in the order differences are reported
_OPTIONS = (("scenarios", "--scenario"), ("controllers", "--controller"), ("param", "--param"),
            ("vary", "--vary"), ("samples", "--samples"), ("seed", "--seed"), ("step_size", "--step-size"),
            ("stop_time", "--stop-time"), ("algorithm", "--algorithm"))


def text_digest(text: str) -> str:
    """SHA-256 of a text, hex, 16 digits."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class SweepArguments:
    """What defines a sweep's runs (not how they are executed).

    Attributes
    ----------
    scenarios
        Scenario names, in order.
    controllers
        Controller names, in order.
    param
        Grid axes ``(key, values)`` with values as canonical text.
    vary
        Ranges ``(key, low, high)`` as canonical text.
    samples, seed
        Latin-hypercube samples (None without ranges) and seed.
    step_size, stop_time
        [s]; stop time None = each scenario's duration.
    algorithm
        Co-simulation algorithm.
    scenario_digests
        Digest of each scenario's text by name.
    fmu_digests
        Digest of each FMU file by file name.
    """

    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    param: tuple[tuple[str, tuple[str, ...]], ...]
    vary: tuple[tuple[str, str, str], ...]
    samples: int | None
    seed: int
    step_size: float
    stop_time: float | None
    algorithm: str
    scenario_digests: Mapping[str, str]
    fmu_digests: Mapping[str, str]

    def as_json(self) -> dict[str, Any]:
        """The arguments as JSON values (lists for tuples)."""
        return {"scenarios": list(self.scenarios), "controllers": list(self.controllers),
                "param": [[k, list(v)] for k, v in self.param], "vary": [list(r) for r in self.vary],
                "samples": self.samples, "seed": self.seed, "step_size": self.step_size,
                "stop_time": self.stop_time, "algorithm": self.algorithm,
                "scenario_digests": dict(self.scenario_digests), "fmu_digests": dict(self.fmu_digests)}


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_state(out_dir: Path, arguments: SweepArguments, *, runs: int, completed: bool,
                counts: Mapping[str, int] | None = None) -> Path:
    """Write ``sweep.json`` (atomically)."""
    document = {"format": FORMAT, "arguments": arguments.as_json(), "runs": runs, "completed": completed,
                "status_counts": dict(counts or {})}
    path = Path(out_dir) / STATE_NAME
    _atomic_write(path, json.dumps(document, indent=2) + "\n")
    return path


def read_state(out_dir: Path) -> dict[str, Any]:
    """The ``sweep.json`` document of ``out_dir``.

    Raises
    ------
    ConfigurationError
        It is missing or not a sweep's file.
    """
    path = Path(out_dir) / STATE_NAME
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigurationError(f"--resume: {out_dir} holds no sweep ({STATE_NAME} is missing)") from None
    except (OSError, ValueError) as exc:
        raise ConfigurationError(f"--resume: cannot read {path}: {exc}") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise ConfigurationError(f"--resume: {path} is not a {FORMAT} file")
    return document


def _show(field: str, value: Any) -> str:
    """An argument as it is written on the command line."""
    if value is None or value == []:
        return "none"
    if field == "param":
        return " ".join(f"{k}={','.join(v)}" for k, v in value)
    if field == "vary":
        return " ".join(f"{k}={lo}:{hi}" for k, lo, hi in value)
    if isinstance(value, list):
        return " ".join(str(v) for v in value)
    return str(value)


def _differences(before: Mapping[str, Any], now: Mapping[str, Any]) -> Sequence[str]:
    out = []
    for field, option in _OPTIONS:
        if before.get(field) != now.get(field):
            out.append(f"{option} {_show(field, now.get(field))} "
                       f"(the sweep was started with {_show(field, before.get(field))})")
    for field, what in (("scenario_digests", "scenario"), ("fmu_digests", "FMU")):
        old, new = before.get(field) or {}, now.get(field) or {}
        for name in sorted(set(old) | set(new)):
            if old.get(name) != new.get(name) and name in old and name in new:
                out.append(f"{what} {name} changed since the sweep was started")
    return out


def check_resume(out_dir: Path, arguments: SweepArguments) -> dict[str, Any]:
    """Refuse ``--resume`` unless ``arguments`` are those of the sweep in ``out_dir``.

    Returns
    -------
    dict
        The stored document.

    Raises
    ------
    ConfigurationError
        Naming the first difference (``--resume with different arguments: --samples 40 (the sweep was started
        with 50)``).
    """
    document = read_state(out_dir)
    differences = _differences(document.get("arguments") or {}, arguments.as_json())
    if differences:
        more = f" (and {len(differences) - 1} more)" if len(differences) > 1 else ""
        raise ConfigurationError(f"--resume with different arguments: {differences[0]}{more}")
    return document
