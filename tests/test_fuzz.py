"""Property-based fuzzing of the two readers of user files: any input gives a parsed object or the reader's
one-line error, never another exception, within a time bound (hypothesis)."""
from __future__ import annotations

import io
import time
import zipfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.master.errors import ConfigurationError
from cosim.master.ssp import load_ssp
from plant.scenario import Scenario, ScenarioError, parse_scenario

VALID = """name = "fuzz"
speed_kmh = 30.0
duration_s = 2.0
[[road.left]]
type = "bump"
start_m = 1.0
length_m = 2.0
height_m = 0.05
[road.random]
type = "iso8608"
class = "C"
seed = 3
length_m = 50.0
[lateral]
type = "turn"
radius_m = 100.0
start_s = 0.5
transition_s = 0.5
drive = "a_y"
[longitudinal]
type = "constant"
a_x_m_s2 = -1.0
"""

#: TOML-ish values, keys of the schema and random ones
_values = st.one_of(st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                    st.booleans(), st.text(max_size=12), st.sampled_from(["bump", "ramp", "step", "iso8608", "turn",
                                                                        "sine-dwell", "none", "steering", "A"]))
_keys = st.sampled_from(["name", "speed_kmh", "duration_s", "type", "start_m", "length_m", "height_m", "class",
                         "seed", "radius_m", "angle_deg", "start_s", "transition_s", "drive", "frequency_hz",
                         "dwell_s", "amplitude_factor", "a_x_m_s2", "fade_m", "nonsense"])


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, int):
        return str(v)
    return '"' + v.replace("\\\\", "").replace('"', "").replace("\\n", "") + '"'


@st.composite
def _mutated(draw) -> str:
    """The valid scenario with lines changed, removed, duplicated or added, or a random byte salad."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.text(max_size=400))
    lines = VALID.splitlines()
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.integers(0, 3))
        if action == 0 and "=" in lines[i]:
            lines[i] = f"{lines[i].split('=')[0].strip()} = {_toml_value(draw(_values))}"
        elif action == 1:
            lines.pop(i)
            if not lines:
                lines = [""]
        elif action == 2:
            lines.insert(i, f"{draw(_keys)} = {_toml_value(draw(_values))}")
        else:
            lines.insert(i, draw(st.sampled_from(["[road]", "[[road.right]]", "[lateral]", "[road.random]", "[x]"])))
    return "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_the_scenario_parser_gives_a_scenario_or_one_scenario_error(text):
    started = time.perf_counter()
    try:
        scenario = parse_scenario(text, source="fuzz.toml")
    except ScenarioError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.toml: ")
    else:
        assert isinstance(scenario, Scenario)
    assert time.perf_counter() - started < 2.0


_SSD_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
             'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
             'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="f">')
_SSD_PARTS = [
    '<ssd:System name="s">', "</ssd:System>", "<ssd:Elements>", "</ssd:Elements>",
    '<ssd:Component name="a" source="resources/a.fmu" type="application/x-fmu-sharedlibrary"/>',
    '<ssd:Component name="a" source="../../etc/passwd"/>', "<ssd:Connections>", "</ssd:Connections>",
    '<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>',
    '<ssd:DefaultExperiment startTime="0" stopTime="NaN"/>', '<ssd:DefaultExperiment stopTime="1e400"/>',
    "<![CDATA[x]]>", "<!DOCTYPE x [<!ENTITY e SYSTEM 'file:///etc/passwd'>]>", "&e;", "<ssd:Units/>", "junk",
]


@settings(max_examples=100, deadline=3000, suppress_health_check=[HealthCheck.too_slow,
                                                                    HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(_SSD_PARTS), max_size=10), st.booleans(), st.binary(max_size=64))
def test_the_ssd_reader_gives_a_system_or_one_configuration_error(tmp_path_factory, parts, close, noise):
    text = _SSD_HEAD + "".join(parts) + ("</ssd:SystemStructureDescription>" if close else "")
    folder = tmp_path_factory.mktemp("ssp")
    archive = folder / "fuzz.ssp"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        zf.writestr("SystemStructure.ssd", text.encode() + (noise if not close else b""))
        zf.writestr("resources/a.fmu", noise)
    archive.write_bytes(buffer.getvalue())
    started = time.perf_counter()
    try:
        load_ssp(archive, unpack_dir=folder / "unpacked")
    except ConfigurationError as exc:
        assert "\n" not in str(exc)
    assert time.perf_counter() - started < 3.0
    assert not (folder.parent / "etc").exists()  # nothing extracted outside the unpack folder
