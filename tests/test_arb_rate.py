"""Every law commanding the ARBs respects the actuator's force rate (issue 11: zero constraint violations).

Before the laws rate-limited their ARB commands, every MIMO law and Groundhook exceeded the 20 kN/s of
``plant/vehicle.toml`` on the ramp and the rough roads (the vehicle's actuator slewed at its limit and the commands
ran ahead of it); these short runs of the scenarios where it happened most count the violations of the commands.
"""
from __future__ import annotations

import pytest

from controllers import registry
from controllers.catalogue import baselines, designed
from controllers.closed_loop import simulate_closed_loop
from cosim.study.metrics import command_violations
from plant.params import load_params
from plant.scenario import load_scenario
from plant.scenarios import SCENARIO_DIR

P = load_params()
ACTIVE = designed() + baselines()


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    """The shipped design of each designed controller (synthesised into a temporary cache if missing)."""
    cache = tmp_path_factory.mktemp("designs")
    return {name: registry.synthesize(name, P, cache)[0] for name in designed()}


def _law(name, artifacts):
    return registry.make_law(name, P, artifacts.get(name))


@pytest.mark.parametrize("scenario, stop_time", [("ramp", 3.0), ("iso8608-d-40", 2.0)])
@pytest.mark.parametrize("name", ACTIVE)
def test_arb_commands_stay_within_the_force_rate(name, scenario, stop_time, artifacts):
    res = simulate_closed_loop(_law(name, artifacts), load_scenario(SCENARIO_DIR / f"{scenario}.toml"), P,
                               active_arb=True, stop_time=stop_time)
    v = command_violations(res, P.damper_c_min, P.damper_c_max, P.arb_force_max, P.arb_force_rate_max)
    assert v["violations"] == 0, v
