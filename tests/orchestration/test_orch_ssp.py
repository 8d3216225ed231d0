"""SSP both ways: what ``export-ssp`` writes for other tools, and SSP files run, validated and swept."""

from __future__ import annotations

import re
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from lxml import etree

from nacpg_cosim.orchestration import cli

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).parents[2] / "scenarios"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}


def exported_ssd(package: Path) -> etree._Element:
    with zipfile.ZipFile(package) as archive:
        return etree.fromstring(archive.read("SystemStructure.ssd"))


def test_the_export_names_identifiers_steps_for_each_tool_and_says_what_it_leaves_out(tmp_path, fmu_dir, capsys):
    """OMSimulator refuses 'paper-initial-gait' as a name and reads the step only from its own
    annotation, libcosim only from OSP's; fmpy's read_ssd validates the file against the schema."""
    from fmpy.ssp.ssd import read_ssd

    package = tmp_path / "pig.ssp"
    assert cli.main(["export-ssp", str(SCENARIOS / "paper-initial-gait.yaml"), str(package),
                     "--fmu-dir", str(fmu_dir)]) == 0
    assert "the 1 event(s) of the scenario are not in the package" in capsys.readouterr().err
    root = exported_ssd(package)
    system = root.find("ssd:System", NS)
    assert root.get("name") == system.get("name") == "paper_initial_gait"
    assert "'paper-initial-gait'" in root.get("description")
    assert "its 1 timed event(s) are not in the package" in system.get("description")
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", "20.0")
    assert experiment.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize") == "0.01"
    master = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']//oms:FixedStepMaster", NS)
    assert master.get("stepSize") == "0.01"
    units = {unit.get("name"): dict(unit.find("ssc:BaseUnit", NS).attrib)
             for unit in root.iterfind("ssd:Units/ssc:Unit", NS)}
    assert units["rad"] == {"rad": "1"} and units["m/s"] == {"m": "1", "s": "-1"}
    theta = system.find(".//ssd:Component[@name='cpg']//ssd:Connector[@name='theta_1']/ssc:Real", NS)
    assert theta.get("unit") == "rad"
    assert read_ssd(str(package)).system.name == "paper_initial_gait"


SSD_NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')
UNITS = """
  <ssd:Units>
    <ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
    <ssc:Unit name="deg"><ssc:BaseUnit rad="1" factor="0.017453292519943295"/></ssc:Unit>
    <ssc:Unit name="deg/s"><ssc:BaseUnit rad="1" s="-1" factor="0.017453292519943295"/></ssc:Unit>
    <ssc:Unit name="Hz"><ssc:BaseUnit s="-1"/></ssc:Unit>
  </ssd:Units>"""


def handmade_ssd(system_bindings: str = "", gain_bindings: str = "", connection: str = "", extra: str = "",
                 input_unit: str = "rad") -> str:
    """A sine into a gain as the SSP 1.0 standard writes it (not as the exporter does)."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name="handmade">
  <ssd:System name="sine_gain">{system_bindings}
    <ssd:Elements>
      <ssd:Component name="src" type="application/x-fmu-sharedlibrary" source="resources/OrchSine.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="g" type="application/x-fmu-sharedlibrary" source="resources/OrchGain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="{input_unit}"/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
        </ssd:Connectors>{gain_bindings}
      </ssd:Component>{extra}
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="src" startConnector="y" endElement="g" endConnector="u">{connection}
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>{UNITS}
  <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
"""


SYSTEM_SSV = """
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/sine.ssv"/>
    </ssd:ParameterBindings>"""
SINE_SSV = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet {SSD_NS} version="1.0" name="sine">
  <ssv:Parameters>
    <ssv:Parameter name="src.amplitude"><ssv:Real value="30" unit="deg"/></ssv:Parameter>
    <ssv:Parameter name="src.omega"><ssv:Real value="360" unit="deg/s"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""
INLINE_GAIN = """
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="gain">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="-3"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>"""
SAME_IN_YAML = """\
    stop_time: 0.5
    components:
      src: {fmu: $OrchSine, start: {amplitude: 30 deg, omega: 360 deg/s}}
      g: {fmu: $OrchGain, start: {k: -3}}
    connections: [src.y -> g.u]
    """
"""The hand-made system, as a scenario file: the same start values in the project's units."""


def run_arrays(path: Path) -> dict:
    from nacpg_cosim.orchestration.execution import Execution

    with Execution.from_scenario(path) as execution:
        execution.run()
        return execution.recorder.arrays()


def write_package(path: Path, members: dict[str, bytes | str | Path]) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            data = content.read_bytes() if isinstance(content, Path) else content
            archive.writestr(zipfile.ZipInfo(name), data)
    return path


def line_of(text: str, fragment: str) -> int:
    """The first line of ``text`` holding ``fragment``, from 1."""
    return next(number for number, line in enumerate(text.splitlines(), 1) if fragment in line)


def assert_same_runs(ours: dict, theirs: dict) -> None:
    """Every column of ``ours`` is in ``theirs``, bit for bit."""
    assert set(ours) <= set(theirs)
    for name, values in ours.items():
        assert values.tobytes() == theirs[name].tobytes(), name


def test_a_handmade_ssd_with_an_ssv_set_in_other_units_runs_as_its_scenario_file(tmp_path, fixture_fmus):
    """FMUs and the .ssv beside the .ssd; 30 deg and 360 deg/s converted through the SSD's Units."""
    from orch_fixtures import write_scenario

    resources = tmp_path / "resources"
    resources.mkdir()
    for name in ("OrchSine", "OrchGain"):
        (resources / f"{name}.fmu").write_bytes(fixture_fmus[name].read_bytes())
    (resources / "sine.ssv").write_text(SINE_SSV)
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(handmade_ssd(SYSTEM_SSV, INLINE_GAIN))
    ours = run_arrays(write_scenario(tmp_path, SAME_IN_YAML, fixture_fmus))
    assert_same_runs(ours, run_arrays(ssd))
    assert abs(ours["src.y"]).max() > 0.49 and ours["g.y"][10] == -3 * ours["src.y"][9]


@pytest.mark.parametrize("inside", [True, False], ids=["fmus-inside", "fmus-beside"])
def test_a_handmade_package_runs_with_its_fmus_inside_or_beside_it(tmp_path, fixture_fmus, inside):
    from orch_fixtures import write_scenario

    fmus = {f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}
    if not inside:
        for member, fmu in fmus.items():
            (tmp_path / member).parent.mkdir(exist_ok=True)
            (tmp_path / member).write_bytes(fmu.read_bytes())
    package = write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": handmade_ssd(SYSTEM_SSV, INLINE_GAIN), "resources/sine.ssv": SINE_SSV,
        **(fmus if inside else {})})
    assert_same_runs(run_arrays(write_scenario(tmp_path, SAME_IN_YAML, fixture_fmus)), run_arrays(package))


def test_fmpys_ssp_runner_agrees_on_a_handmade_two_component_package(tmp_path, fixture_fmus):
    """fmpy 0.3.32's simulate_ssp applies no parameter binding of the file (only its own
    parameter_set argument), so the package it is compared on has none: the FMUs' defaults."""
    from fmpy.ssp.simulation import simulate_ssp

    package = write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": handmade_ssd(),
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    ours = run_arrays(package)
    theirs = simulate_ssp(str(package), stop_time=0.5, step_size=0.01)
    for name in ("src.y", "g.y"):  # fmpy labels a row with its step's start time, values after it;
        # its time is a running sum of steps, ours start + n step: a last bit apart
        np.testing.assert_allclose(theirs[name][:50], ours[name][1:51], rtol=0, atol=1e-12)
    assert ours["g.y"][10] == 2 * ours["src.y"][9] != 0  # OrchGain's own k


def test_a_scenario_file_adds_start_values_events_and_outputs_to_a_system(tmp_path, fixture_fmus):
    from orch_fixtures import write_scenario

    write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": handmade_ssd(SYSTEM_SSV, INLINE_GAIN), "resources/sine.ssv": SINE_SSV,
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    on_top = "events: [{at: 0.2, set: {g.k: 1}}]\noutputs: [g.y, src.y]\nstop_time: 0.4\n"
    on_system = write_scenario(tmp_path, "system: plant.ssp\ncomponents: {g: {start: {k: 4}}}\n" + on_top,
                               fixture_fmus, "on.yaml")
    whole = write_scenario(tmp_path, textwrap.dedent(SAME_IN_YAML).replace("k: -3", "k: 4")
                           .replace("stop_time: 0.5", "") + on_top, fixture_fmus, "whole.yaml")
    ours, theirs = run_arrays(whole), run_arrays(on_system)
    assert list(theirs) == ["time", "g.y", "src.y"] and len(theirs["time"]) == 41
    assert_same_runs(ours, theirs)
    assert ours["g.y"][20] == 4 * ours["src.y"][19] and ours["g.y"][21] == ours["src.y"][20]


def test_what_the_importer_does_not_support_is_refused_by_name_and_line(tmp_path, fixture_fmus, capsys):
    mapping = """
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/sine.ssv"><ssd:ParameterMapping source="m.ssm"/></ssd:ParameterBinding>
    </ssd:ParameterBindings>"""
    nested = """
      <ssd:System name="inner"/>"""
    text = handmade_ssd(mapping, connection='<ssc:LinearTransformation factor="2" offset="0"/>', extra=nested,
                        input_unit="deg")
    package = write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": text, "resources/sine.ssv": SINE_SSV,
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    assert cli.main(["validate", str(package)]) == 2
    err = capsys.readouterr().err
    for element, fragment in (("ssd:ParameterMapping: parameter mappings", "<ssd:ParameterMapping"),
                              ("ssd:System: nested systems", '<ssd:System name="inner"'),
                              ("ssc:LinearTransformation: transformations on connections", "LinearTransformation"),
                              ("connector g.u is in deg but its FMU variable in rad", 'name="u"')):
        assert f"{package}:{line_of(text, fragment)}: {element}" in err
    assert "4 problems" in err


LAUGHS = "".join(f'  <!ENTITY lol{k} "{("&lol%s;" % (k - 1 if k > 1 else "")) * 10}">\n' for k in range(1, 10))
BOMB = f"""<?xml version="1.0"?>
<!DOCTYPE lolz [
  <!ENTITY lol "lol">
{LAUGHS}]>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name="&lol9;"/>
"""
"""A billion laughs: 10^9 'lol's once &lol9; is expanded."""
EXTERNAL = f"""<?xml version="1.0"?>
<!DOCTYPE ssd [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name="x"><ssd:System name="&secret;"/>
</ssd:SystemStructureDescription>
"""


@pytest.mark.parametrize("document", [BOMB, EXTERNAL], ids=["xml-bomb", "external-entity"])
def test_a_document_with_entities_is_refused_unexpanded(tmp_path, capsys, document):
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(document)
    assert cli.main(["validate", str(ssd)]) == 2
    err = capsys.readouterr().err
    assert f"{ssd}:1: SystemStructure.ssd: a DOCTYPE is not accepted" in err
    assert "root:" not in err and "lollol" not in err and len(err) < 500


def test_an_entity_in_a_parameter_set_is_refused_naming_its_file(tmp_path, fixture_fmus, capsys):
    text = handmade_ssd(SYSTEM_SSV)
    package = write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": text, "resources/sine.ssv": EXTERNAL,
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    assert cli.main(["validate", str(package)]) == 2
    err = capsys.readouterr().err
    assert f"{package}:{line_of(text, 'sine.ssv')}: resources/sine.ssv: a DOCTYPE is not accepted" in err
    assert "(line 1 of resources/sine.ssv)" in err and "root:" not in err


def test_a_package_with_a_member_leaving_its_folder_is_refused_with_nothing_written(tmp_path, fixture_fmus,
                                                                                       capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    package = write_package(folder / "evil.ssp", {
        "SystemStructure.ssd": handmade_ssd(), "../x": b"outside", "/tmp/y": b"outside",
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    before = sorted(tmp_path.rglob("*"))
    assert cli.main(["run", str(package), "--results", str(folder / "out")]) == 2
    err = capsys.readouterr().err
    assert "the member '../x' would extract outside the package's folder" in err
    assert "the member '/tmp/y' would extract" in err
    assert sorted(tmp_path.rglob("*")) == before and not Path("/tmp/y").exists()


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda path: path.stem)
def test_export_then_import_runs_every_shipped_scenario_the_same_bit_for_bit(tmp_path, fmu_dir, path):
    """Events aside (SSP has none): each scenario without its events, for 2 s (fig2d's Hopf CPG
    diverges at 3.1 s), recorded every step."""
    import dataclasses

    from nacpg_cosim.components.build import BuiltinLocator
    from nacpg_cosim.orchestration.execution import Execution
    from nacpg_cosim.orchestration.scenario_file import load_scenario
    from nacpg_cosim.orchestration.ssp import export_ssp

    scenario = dataclasses.replace(load_scenario(path), events=(), stop_time=2.0, output_interval=None)
    package = tmp_path / "s.ssp"
    runs = []
    for source in (scenario, package):
        with Execution.from_scenario(source, BuiltinLocator(fmu_dir)) as execution:
            if source is scenario:
                assert export_ssp(execution.system, package) == []
            execution.run()
            runs.append(execution.recorder.arrays())
    assert_same_runs(*runs)
    assert len(runs[0]["time"]) == 201
    imported = load_scenario(package)  # the times from the DefaultExperiment and the step annotations
    assert (imported.start_time, imported.stop_time, imported.step_size) == (0.0, 2.0, 0.01)


@given(st.text(max_size=40))
def test_an_exported_name_is_an_ssp_identifier_and_an_identifier_stays_as_it_is(name):
    from nacpg_cosim.orchestration.ssp import identifier

    made = identifier(name)
    assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", made) and identifier(made) == made
    assert len(made) in (len(name), len(name) + 1)


@pytest.fixture(scope="module")
def beside(tmp_path_factory, fixture_fmus) -> Path:
    """A folder with the sine and the gain FMUs under resources/, for .ssd files beside them."""
    folder = tmp_path_factory.mktemp("beside")
    (folder / "resources").mkdir()
    for name in ("OrchSine", "OrchGain"):
        (folder / "resources" / f"{name}.fmu").write_bytes(fixture_fmus[name].read_bytes())
    return folder


ANGULAR = {"amplitude": ["rad", "deg"], "omega": ["rad/s", "deg/s", "rpm"]}
"""The sine's parameters, and the project's units of their dimension."""


@given(st.sampled_from(sorted(ANGULAR)).flatmap(lambda name: st.tuples(st.just(name), st.sampled_from(ANGULAR[name]))),
       st.floats(-1e6, 1e6, allow_nan=False))
def test_a_parameter_in_an_ssp_unit_gets_the_value_a_scenario_file_gives_it_in_that_unit(beside, parameter, value):
    """The SSD defines the unit by its SI exponents and factor, as SSP does; the scenario file
    knows it by name: both give the FMU the same double."""
    from nacpg_cosim.orchestration.scenario_file import load_scenario
    from nacpg_cosim.orchestration.units import DIMENSIONS, SI_EXPONENTS, UNITS, parse_quantity

    name, unit = parameter
    factor, dimension = UNITS[unit]
    exponents = " ".join(f'{key}="{power}"' for key, power in zip(SI_EXPONENTS, DIMENSIONS[dimension]) if power)
    binding = f"""
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="src.{name}"><ssv:Real value="{value!r}" unit="u"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"""
    text = handmade_ssd(binding).replace('<ssd:Units>', f'<ssd:Units>\n    <ssc:Unit name="u"><ssc:BaseUnit '
                                         f'{exponents} factor="{factor!r}"/></ssc:Unit>')
    (beside / "SystemStructure.ssd").write_text(text)
    [setting] = next(c for c in load_scenario(beside / "SystemStructure.ssd").components if c.name == "src").start
    declared = {"amplitude": "rad", "omega": "rad/s"}[name]
    assert setting.value.magnitude == parse_quantity(f"{value!r} {unit}").to(declared)


def test_a_parameter_in_ssps_hz_is_not_the_projects_angular_hz(beside, capsys):
    """SSP defines units by their SI exponents: its Hz is 1/s, and an angular frequency in rad/s
    is not in it (a scenario file's Hz is 2 pi rad/s)."""
    binding = """
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="src.omega"><ssv:Real value="1" unit="Hz"/></ssv:Parameter>
        <ssv:Parameter name="src.amplitude"><ssv:Real value="1" unit="parsec"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"""
    (beside / "SystemStructure.ssd").write_text(handmade_ssd(binding))
    assert cli.main(["validate", str(beside / "SystemStructure.ssd")]) == 2
    err = capsys.readouterr().err
    assert "parameter 'src.omega': unit 'Hz' does not fit the variable's unit 'rad/s'" in err
    assert "parameter 'src.amplitude': unit 'parsec' is neither in the SSD's ssd:Units nor one of the FMU's" in err


def test_an_export_without_start_values_runs_as_is_in_fmpy_and_libcosim(tmp_path, fixture_fmus):
    """What fmpy's simulate_ssp runs of a package without being given a parameter set: the
    same trajectory, when the system sets no start value (fmpy applies none of the file's)."""
    from fmpy.ssp.simulation import simulate_ssp
    from orch_fixtures import write_scenario
    from orch_libcosim import run_ssp_with_libcosim

    from nacpg_cosim.orchestration.execution import Execution
    from nacpg_cosim.orchestration.ssp import export_ssp

    scenario = write_scenario(tmp_path, "stop_time: 0.5\ncomponents: {src: {fmu: $OrchSine}, g: {fmu: $OrchGain}}\n"
                                        "connections: [src.y -> g.u]\n", fixture_fmus)
    package = tmp_path / "s.ssp"
    with Execution.from_scenario(scenario) as execution:
        assert export_ssp(execution.system, package) == []
        execution.run()
        ours = execution.recorder.arrays()
        libcosim = run_ssp_with_libcosim(package, execution.system)
    fmpy = simulate_ssp(str(package), stop_time=0.5, step_size=0.01)
    for name in ("src.y", "g.y"):  # libcosim's time is whole nanoseconds, fmpy's a sum of steps: a last bit apart
        np.testing.assert_allclose(libcosim[name], ours[name][1:], rtol=0, atol=1e-12)
        np.testing.assert_allclose(fmpy[name][:50], ours[name][1:51], rtol=0, atol=1e-12)
    assert ours["g.y"][10] == 2 * ours["src.y"][9] != 0


def test_validate_reads_a_packages_times_and_names_from_it(tmp_path, fixture_fmus, capsys):
    """The stop time from the DefaultExperiment (0.5 s), the step from the FMUs' (0.01 s) where no
    annotation gives one, the name from the system."""
    package = write_package(tmp_path / "plant.ssp", {
        "SystemStructure.ssd": handmade_ssd(SYSTEM_SSV, INLINE_GAIN), "resources/sine.ssv": SINE_SSV,
        **{f"resources/{name}.fmu": fixture_fmus[name] for name in ("OrchSine", "OrchGain")}})
    assert cli.main(["validate", str(package)]) == 0
    assert capsys.readouterr().out.startswith(
        "sine_gain: OK: 2 components, 1 connection, 0 events, 4 outputs, 50 steps of 0.01 s\n")
    assert cli.main(["validate", str(package), "--set", "src.amplitude=2", "--stop-time", "0.2"]) == 0
    assert "20 steps of 0.01 s" in capsys.readouterr().out  # --set and --stop-time on top, as on a file
    assert cli.main(["validate", str(package), "--set", "src.amplitude=11"]) == 2
    assert "the FMU refused the start value src.amplitude = 11" in capsys.readouterr().err
