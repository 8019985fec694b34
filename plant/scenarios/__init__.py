"""The scenario catalogue: the built-in test cases of thesis chapter 6 and user scenario files.

The built-ins are the TOML files of this folder (``plant/scenarios/``): the thesis's ``turn-180``, ``ramp``,
``two-bumps`` and ``sine-dwell`` (Tables 6.1, 6.5, 6.9 and section 6.5), the steered ``turn-180-steer`` and the
ISO 8608 random roads ``iso8608-<class>-<km/h>``; a scenario is named by its file stem.
"""
from __future__ import annotations

import os
from pathlib import Path

from plant.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["SCENARIO_DIR", "builtin_scenarios", "resolve_scenario", "scenario_path"]

#: where the built-in scenario files live
SCENARIO_DIR: Path = Path(__file__).resolve().parent


def builtin_scenarios() -> dict[str, Path]:
    """The built-in scenarios, by name (file stem), sorted by name.

    Returns
    -------
    dict of str to Path
    """
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.toml"))}


def scenario_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The file of a built-in scenario name, or the given path of a user's scenario file.

    Raises
    ------
    ScenarioError
        Unknown name (the message lists the built-in names) or missing file.
    """
    builtins = builtin_scenarios()
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, str) and text in builtins:
        return builtins[text]
    path = Path(text)
    if path.is_file():
        return path
    looks_like_path = path.suffix != "" or os.sep in text or (os.altsep is not None and os.altsep in text)
    if looks_like_path:
        raise ScenarioError(text, "", "no such scenario file")
    raise ScenarioError(text, "", f"unknown scenario (built-in: {', '.join(builtins)}; "
                                  f"or give the path of a .toml file)")


def resolve_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Load a built-in scenario by name, or a user scenario file by path.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name (``"ramp"``), or the path of a ``.toml`` file. A built-in name wins over a file of
        the same name in the working directory.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown name (the message lists the built-in names), unreadable file, or malformed scenario.
    """
    return load_scenario(scenario_path(name_or_path))
