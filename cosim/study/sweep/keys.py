"""Sweep keys: what ``--param KEY=...`` and ``--vary KEY=...`` of ``cosim sweep`` may name.

Two kinds:

* **Parameter keys** are those of ``cosim run --param``: ``name`` reaches every component with a parameter of
  that name (``mass`` reaches the vehicle and the road), ``component.name`` one component (``vehicle.ixx``).
  A sweep varies numbers, so the parameter must be Real or Integer.
* **Scenario keys** rewrite the scenario's TOML text for the run.  ``road.seed`` is the integer ``seed`` of
  the scenario's ``[road.random]`` table (an ISO 8608 road): each value is another road of the same class.
  The rewritten text is parsed again and must give the same scenario but for that value, so a rewrite can
  never change anything else.

:func:`resolve_keys` checks the keys once, at the edge, against the scenarios and the controllers' FMUs.
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

from cosim.master.errors import ConfigurationError
from cosim.master.system import System
from plant.scenario import ScenarioError, parse_scenario

from ..spec import ScenarioSource, route_parameters

__all__ = ["SweepKey", "SCENARIO_KEYS", "resolve_keys", "apply_scenario_values", "rewrite_road_seed"]

_NUMERIC_TYPES = ("Real", "Integer")


@dataclass(frozen=True)
class SweepKey:
    """A key a sweep varies.

    Attributes
    ----------
    name
        As given on the command line.
    kind
        ``"parameter"`` (an FMU parameter, passed as ``--param``) or ``"scenario"`` (rewrites the scenario text).
    integer
        Values are integers (an Integer parameter, a seed); a range then samples integers.
    """

    name: str
    kind: str
    integer: bool


# --- scenario keys ----------------------------------------------------------------------------------

_TABLE = re.compile(r"^\s*\[\s*road\s*\.\s*random\s*\]\s*(#.*)?$")
_ANY_TABLE = re.compile(r"^\s*\[")
_SEED = re.compile(r"^(\s*seed\s*=\s*)([^#]*?)(\s*(#.*)?)$")


def rewrite_road_seed(source: ScenarioSource, seed: int) -> ScenarioSource:
    """``source`` with its ``[road.random]`` ``seed`` set to ``seed``.

    Raises
    ------
    ConfigurationError
        The scenario has no random road, or its seed line cannot be rewritten safely.
    """
    random = source.scenario.road.random
    if random is None:
        raise ConfigurationError(f"road.seed: scenario '{source.name}' has no [road.random] table to reseed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigurationError(f"road.seed: must be an integer >= 0, got {seed!r}")
    lines = source.text.splitlines(keepends=True)
    in_table, done = False, False
    for i, line in enumerate(lines):
        body = line.rstrip("\r\n")
        if _ANY_TABLE.match(body):
            in_table = bool(_TABLE.match(body))
            continue
        match = _SEED.match(body) if in_table else None
        if match:
            lines[i] = match.group(1) + str(seed) + match.group(3) + line[len(body):]
            done = True
            break
    text = "".join(lines)
    expected = dataclasses.replace(source.scenario, road=dataclasses.replace(
        source.scenario.road, random=dataclasses.replace(random, seed=seed)))
    try:
        ok = done and parse_scenario(text, source=source.name) == expected
    except ScenarioError:
        ok = False
    if not ok:
        raise ConfigurationError(f"road.seed: cannot rewrite the seed of [road.random] in scenario '{source.name}' "
                                 "(write it as a 'seed = N' line of that table)")
    return ScenarioSource(source.name, expected, text, source.path)


#: scenario keys by name: how each rewrites a scenario
SCENARIO_KEYS: Mapping[str, Callable[[ScenarioSource, int], ScenarioSource]] = {"road.seed": rewrite_road_seed}


def apply_scenario_values(source: ScenarioSource, values: Mapping[str, object]) -> ScenarioSource:
    """``source`` rewritten by the scenario keys among ``values`` (other keys are ignored)."""
    for name, value in values.items():
        rewrite = SCENARIO_KEYS.get(name)
        if rewrite is not None:
            source = rewrite(source, value)
    return source


# --- checking the keys ------------------------------------------------------------------------------

def _parameter_types(key: str, system: System) -> list[str]:
    """Types of the variables ``key`` reaches in ``system`` (routing as :func:`route_parameters`)."""
    comp, _, name = key.rpartition(".")
    comps = [comp] if comp else system.names
    types = []
    for c in comps:
        info = system.variables(c).get(name)
        if info is not None and info.causality == "parameter":
            types.append(info.type)
    return types


def resolve_keys(names: Sequence[str], option_of: Mapping[str, str], sources: Sequence[ScenarioSource],
                 systems: Mapping[str, System]) -> dict[str, SweepKey]:
    """Check the sweep's keys and tell their kind.

    Parameters
    ----------
    names
        The keys, in command-line order.
    option_of
        The option each key came with (``--param`` or ``--vary``), for messages.
    sources
        The sweep's scenarios (a scenario key must apply to every one).
    systems
        A car system per controller (its FMUs tell which parameters exist and their types).

    Returns
    -------
    dict
        :class:`SweepKey` by name.

    Raises
    ------
    ConfigurationError
        One line naming the key and the problem: unknown key, a non-numeric parameter, a scenario key that does
        not apply to a scenario.
    """
    keys: dict[str, SweepKey] = {}
    for name in names:
        option = option_of.get(name, "--param")
        if name in SCENARIO_KEYS:
            for source in sources:
                if source.scenario.road.random is None:
                    raise ConfigurationError(f"{option} {name}: scenario '{source.name}' has no [road.random] "
                                             "table (road.seed varies the seed of an ISO 8608 road)")
            keys[name] = SweepKey(name, "scenario", True)
            continue
        types: set[str] = set()
        for controller, system in systems.items():
            try:
                route_parameters({name: "0"}, system)
            except ConfigurationError as exc:
                message = str(exc).replace("--param ", f"{option} ", 1)
                raise ConfigurationError(f"{message} (controller '{controller}')" if len(systems) > 1
                                         else message) from None
            types.update(_parameter_types(name, system))
        odd = sorted(types - set(_NUMERIC_TYPES))
        if odd:
            raise ConfigurationError(f"{option} {name}: a {odd[0]} parameter; a sweep varies numbers "
                                     f"(scenario keys: {', '.join(SCENARIO_KEYS)})")
        keys[name] = SweepKey(name, "parameter", types == {"Integer"})
    return keys
