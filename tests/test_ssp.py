"""SSP 1.0: export validates and reads back with fmpy, round trip bit for bit, third-party archives, bad input."""
from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd, validate_tree
from fmpy.util import read_csv
from lxml import etree

from cosim.cli import main
from cosim.master.errors import ConfigurationError
from cosim.master.execution import simulate_system
from cosim.master.ssp import STEP_ANNOTATION, load_ssp
from cosim.master.system import Component, System, connect
from plant.scenarios import scenario_path


def _cosim(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, err, *words):
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("cosim: error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture(scope="module")
def exported(built_fmus, tmp_path_factory):
    """The ramp / passive car system exported with the CLI (1 s)."""
    out = tmp_path_factory.mktemp("ssp") / "ramp-passive.ssp"
    assert main(["export-ssp", "--scenario", "ramp", "--controller", "passive", "--stop-time", "1",
                 "--fmu-dir", str(built_fmus), str(out)]) == 0
    return out


def test_export_validates_and_reads_back_with_fmpy(exported):
    with zipfile.ZipFile(exported) as zf:
        names = set(zf.namelist())
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert {"SystemStructure.ssd", "resources/Road.fmu", "resources/Vehicle.fmu", "resources/Passive.fmu"} <= names
    validate_tree(root, "SystemStructureDescription.xsd")  # raises on a schema violation
    ssd = read_ssd(str(exported), validate=True)
    comps = {c.name: c for c in ssd.system.elements}
    assert list(comps) == ["road", "vehicle", "controller"]
    assert comps["controller"].source == "resources/Passive.fmu"
    kinds = {c.name: c.kind for c in comps["vehicle"].connectors}
    assert kinds["road_z_fl"] == "input" and kinds["heave"] == "output" and kinds["active_arb"] == "parameter"
    road_params = {p.name: p for b in comps["road"].parameterBindings for s in b.parameterValues for p in s.parameters}
    assert road_params["scenario"].type == "String"
    assert road_params["scenario"].value == scenario_path("ramp").read_text()
    # road->vehicle 12, vehicle->controller 20, controller->vehicle 6, vehicle->road 1
    assert len(ssd.system.connections) == 39
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    exp = root.find("ssd:DefaultExperiment", ns)
    assert float(exp.get("stopTime")) == 1.0
    annotation = exp.find("ssd:Annotations/ssc:Annotation", ns)
    assert annotation.get("type") == STEP_ANNOTATION and float(annotation[0].get("stepSize")) == 1e-3
    real = root.find(".//ssd:Connector[@name='road_z_fl']/ssc:Real", ns)
    assert real.get("unit") == "m" and root.find("ssd:Units/ssc:Unit[@name='m']", ns) is not None


#: non-default pairs: active ARB, two-track car and a --param override; a non-default step (passive: the only
#: controller without a design sample time)
ROUND_TRIPS = {
    "skyhook-two-track-mass": (["--scenario", "sine-dwell", "--controller", "skyhook", "--param", "mass=2100"],
                               0.001, 2.0),
    "passive-2ms-step": (["--scenario", "ramp", "--controller", "passive", "--param", "vehicle.k_t=250000",
                          "--step-size", "0.002"], 0.002, 1.0),
}


@pytest.mark.parametrize("case", ROUND_TRIPS)
def test_round_trip_equals_cosim_run_bit_for_bit(case, built_fmus, tmp_path, capsys):
    """An exported SSP run by the master gives the very result.csv values of ``cosim run`` of the same pair:
    the parameter bindings (active ARB, two-track, --param) and the step annotation are honoured."""
    args, step, stop = ROUND_TRIPS[case]
    common = [*args, "--stop-time", str(stop), "--fmu-dir", built_fmus]
    archive = tmp_path / "car.ssp"
    code, _, err = _cosim(capsys, "export-ssp", *common, archive)
    assert code == 0, err
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    with zipfile.ZipFile(archive) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    annotation = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", ns)
    assert annotation.get("type") == STEP_ANNOTATION
    assert float(annotation[0].get("stepSize")) == step
    code, _, err = _cosim(capsys, "run", "--ssp", archive, "--out", tmp_path / "ssp")
    assert code == 0, err
    code, _, err = _cosim(capsys, "run", *common, "--out", tmp_path / "run")
    assert code == 0, err
    from_ssp = read_csv(str(tmp_path / "ssp" / "result.csv"))
    direct = read_csv(str(tmp_path / "run" / "result.csv"))
    assert len(direct) == len(from_ssp) == round(stop / step) + 1
    compared = 0
    for component, variable in [("vehicle", n) for n in ("roll", "heave", "pitch_rate", "arb_f_front", "tire_f_fl",
                                                         "yaw_rate", "damper_c_rr")] + [("controller", "c_cmd_fl")]:
        assert np.array_equal(from_ssp[f"{component}.{variable}"], direct[variable]), variable
        compared += 1
    assert compared == 8 and np.max(np.abs(direct["roll"])) > 1e-3


def test_dropping_the_parameter_bindings_changes_the_result(built_fmus, tmp_path, capsys):
    """The round trip above can fail: without its --param the same pair gives other numbers."""
    out = {}
    for name, extra in (("with", ["--param", "mass=2100"]), ("without", [])):
        code, _, err = _cosim(capsys, "run", "--scenario", "sine-dwell", "--controller", "skyhook", "--stop-time", "2",
                              *extra, "--fmu-dir", built_fmus, "--out", tmp_path / name)
        assert code == 0, err
        out[name] = read_csv(str(tmp_path / name / "result.csv"))
    assert not np.array_equal(out["with"]["roll"], out["without"]["roll"])


# --- a third-party-like archive, written by hand ---------------------------------------------------------------
SSD_NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')

SSV = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet {SSD_NS} version="1.0" name="lag-params">
  <ssv:Parameters>
    <ssv:Parameter name="lag.b"><ssv:Real value="2.5"/></ssv:Parameter>
    <ssv:Parameter name="lag.not_a_variable"><ssv:Real value="1"/></ssv:Parameter>
    <ssv:Parameter name="other.b"><ssv:Real value="99"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def _ssd(system_extra="", elements_extra="", connection_extra="", gain_binding_extra="", units="",
         lag_unit="", gain_unit=""):
    unit = lambda u: f'<ssc:Real unit="{u}"/>' if u else "<ssc:Real/>"  # noqa: E731
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name="third-party">
  <ssd:System name="chain">
    <ssd:Elements>
      <ssd:Component name="src" source="resources/cosimfx_source.fmu">
        <ssd:Connectors><ssd:Connector name="y_ramp" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="gain" source="./resources/cosimfx_gain.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"/>
          <ssd:Connector name="y" kind="output">{unit(gain_unit)}</ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="gain-params">
                <ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="3.0"/></ssv:Parameter></ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
            {gain_binding_extra}
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="lag" source="resources/cosimfx_lag.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input">{unit(lag_unit)}</ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="parameters/lag.ssv" prefix="lag."/>
        </ssd:ParameterBindings>
      </ssd:Component>
      {elements_extra}
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="src" startConnector="y_ramp" endElement="gain" endConnector="u"/>
      <ssd:Connection startElement="gain" startConnector="y" endElement="lag" endConnector="u"
        >{connection_extra}</ssd:Connection>
    </ssd:Connections>
    {system_extra}
  </ssd:System>
  {units}
  <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
"""


def _archive(path, fmus, ssd):
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.writestr("parameters/lag.ssv", SSV)
        for name in ("source", "gain", "lag"):
            zf.write(fmus[name], f"resources/cosimfx_{name}.fmu")
    return path


def test_third_party_archive_runs_with_its_bindings(cosim_test_fmus, tmp_path, capsys):
    ssp = _archive(tmp_path / "chain.ssp", cosim_test_fmus, _ssd())
    read_ssd(str(ssp), validate=True)  # a valid SSP 1.0 file
    system, step, stop = load_ssp(ssp, unpack_dir=tmp_path / "unpacked")
    assert (step, stop) == (None, 0.5)
    assert system.component("gain").parameters == {"k": 3.0}
    assert system.component("lag").parameters == {"b": 2.5}  # prefix removed, unknown names ignored

    code, _, err = _cosim(capsys, "run", "--ssp", ssp, "--step-size", "0.01", "--out", tmp_path / "run")
    assert code == 0, err
    r = read_csv(str(tmp_path / "run" / "result.csv"))
    assert np.array_equal(r["gain.y"], 3.0 * r["src.y_ramp"])
    plain = System([Component("src", cosim_test_fmus["source"]), Component("gain", cosim_test_fmus["gain"]),
                    Component("lag", cosim_test_fmus["lag"])],
                   [connect("src.y_ramp", "gain.u"), connect("gain.y", "lag.u")])
    default = simulate_system(plain, stop_time=0.5, step_size=0.01).samples
    plain.component("gain").parameters["k"] = 3.0
    plain.component("lag").parameters["b"] = 2.5
    bound = simulate_system(plain, stop_time=0.5, step_size=0.01).samples
    assert np.array_equal(r["lag.x"], bound["lag.x"])
    assert r["lag.x"][-1] == pytest.approx(7.5 * default["lag.x"][-1])


@pytest.mark.parametrize("change, words", [
    (dict(elements_extra='<ssd:System name="sub"/>'), ["ssd:System 'sub'", "nested system"]),
    (dict(system_extra='<ssd:SignalDictionaries><ssd:SignalDictionary name="bus" source="bus.ssb"/>'
                       '</ssd:SignalDictionaries>'), ["ssd:SignalDictionaries", "signal dictionaries"]),
    (dict(gain_binding_extra='<ssd:ParameterMapping source="map.ssm"/>'),
     ["ssd:ParameterMapping", "parameter mapping"]),
    (dict(connection_extra='<ssc:LinearTransformation factor="2"/>'), ["ssc:LinearTransformation", "transformation"]),
    (dict(gain_unit="m", lag_unit="mm",
          units='<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
                '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>'),
     ["ssd:Connection", "unit conversion from m to mm"]),
    (dict(gain_unit="m", lag_unit="mm"), ["unit conversion from m to mm"]),  # units not defined in the SSD
    (dict(replace=('type="application/x-fmu-sharedlibrary"', 'type="application/x-ssp-package"')),
     ["ssd:Component 'gain'", "application/x-ssp-package"]),
    (dict(replace=('<ssd:System name="chain">', '<ssd:System name="chain"><ssd:Connectors>'
                   '<ssd:Connector name="out" kind="output"/></ssd:Connectors>')),
     ["ssd:Connectors", "system connectors"]),
])
def test_unsupported_elements_fail_with_one_line(cosim_test_fmus, tmp_path, capsys, change, words):
    change = dict(change)
    old, new = change.pop("replace", ("", ""))
    ssp = _archive(tmp_path / "bad.ssp", cosim_test_fmus, _ssd(**change).replace(old, new))
    with zipfile.ZipFile(ssp) as zf:
        validate_tree(etree.fromstring(zf.read("SystemStructure.ssd")), "SystemStructureDescription.xsd")
    with pytest.raises(ConfigurationError) as exc:
        load_ssp(ssp, unpack_dir=tmp_path / "u")
    assert "\n" not in str(exc.value)
    for w in words:
        assert w in str(exc.value)
    code, _, err = _cosim(capsys, "run", "--ssp", ssp, "--out", tmp_path / "run")
    _one_line_error(code, err, *words)


def test_cli_bad_inputs_exit_2(cosim_test_fmus, tmp_path, capsys):
    good = _archive(tmp_path / "chain.ssp", cosim_test_fmus, _ssd())
    _one_line_error(*_cosim(capsys, "run", "--out", tmp_path / "o")[::2], "--scenario", "--ssp")
    _one_line_error(*_cosim(capsys, "run", "--ssp", good, "--scenario", "ramp", "--out", tmp_path / "o")[::2],
                    "not both")
    _one_line_error(*_cosim(capsys, "run", "--ssp", tmp_path / "missing.ssp", "--out", tmp_path / "o")[::2],
                    "missing.ssp")
    (tmp_path / "junk.ssp").write_text("not a zip")
    _one_line_error(*_cosim(capsys, "run", "--ssp", tmp_path / "junk.ssp", "--out", tmp_path / "o")[::2],
                    "junk.ssp", "not an SSP archive")
    invalid = _archive(tmp_path / "invalid.ssp", cosim_test_fmus, _ssd().replace('version="1.0" name="third-party"',
                                                                                  'name="third-party"'))
    _one_line_error(*_cosim(capsys, "run", "--ssp", invalid, "--out", tmp_path / "o")[::2], "schema")
    wrong = _archive(tmp_path / "wrong.ssp", cosim_test_fmus, _ssd().replace('name="y_ramp" kind="output"',
                                                                              'name="y_rmp" kind="output"'))
    _one_line_error(*_cosim(capsys, "run", "--ssp", wrong, "--out", tmp_path / "o")[::2], "y_rmp")
    _one_line_error(*_cosim(capsys, "export-ssp", "--scenario", "nope", "--controller", "passive",
                            tmp_path / "x.ssp")[::2])
    _one_line_error(*_cosim(capsys, "export-ssp", "--scenario", "ramp", "--controller", "nope",
                            tmp_path / "x.ssp")[::2], "nope")
