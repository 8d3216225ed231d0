"""FMI 3.0 co-simulation FMUs in the orchestrator, alone and beside FMI 2.0 ones."""

import json
import textwrap
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from orch_fixtures import build_fmi3_fixture, description_only_fmu, write_scenario

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.cli import main
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario, parse_scenario
from nacpg_cosim.orchestration.ssp import export_ssp
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration

PAPER = """\
stop_time: 2.0
step_size: 0.01
components:
  cpg:
    fmu: {cpg}
    start: {{omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
            dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}}
  fish: {{fmu: {fish}}}
connections: [cpg.theta_1 -> fish.theta_cmd_1, cpg.theta_2 -> fish.theta_cmd_2,
              cpg.theta_3 -> fish.theta_cmd_3, cpg.theta_4 -> fish.theta_cmd_4]
events:
  - {{at: 1.0, set: {{cpg.A_4: 30 deg}}}}
outputs: [cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4, fish.x, fish.y, fish.vx, fish.vy,
          fish.u, fish.v]
"""


@pytest.fixture(scope="module")
def types3():
    return build_fmi3_fixture("OrchTypes3")


@pytest.fixture
def fmi3_dir(fmu_dir):
    """The folder of the native FMI 3.0 FMUs; skips while the build does not make them."""
    folder = fmu_dir / "fmi3"
    if not all((folder / f"{name}.fmu").exists() for name in ("NACPG", "RoboticFish")):
        pytest.skip("the build makes no FMI 3.0 FMUs yet (fmi3/NACPG.fmu, fmi3/RoboticFish.fmu)")
    return fmu_dir


def run(text: str, fmu_dir=None, **kwargs) -> dict[str, np.ndarray]:
    system = resolve(parse_scenario(text), BuiltinLocator(fmu_dir) if fmu_dir else BuiltinLocator())
    with Execution(system, owns_system=True, **kwargs) as execution:
        execution.initialize()
        execution.run()
        return execution.recorder.arrays()


# --- the pythonfmu3 fixture: every scalar type ------------------------------------------------
def test_an_fmi3_fmu_driven_by_an_fmi2_one_computes_from_its_inputs(tmp_path, fixture_fmus, types3):
    text = """\
        stop_time: 1.0
        step_size: 0.05
        components:
          src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1.5 Hz}}
          t3: {fmu: $OrchTypes3, start: {gain: 3, mode: 2, enabled: true, offset_value: 0.25}}
          g: {fmu: $OrchGain, start: {k: -2}}
        connections: [src.y -> t3.u, t3.y -> g.u]
        outputs: [src.y, t3.y, g.y]
        """
    scenario = write_scenario(tmp_path, text, {**fixture_fmus, "OrchTypes3": types3})
    with Execution.from_scenario(scenario) as execution:
        execution.run()
        arrays = execution.recorder.arrays()
    # Jacobi: each step, t3 computes y from the u it was given, src's y before the step
    np.testing.assert_array_equal(arrays["t3.y"][1:], -(3 * arrays["src.y"][:-1]) + 0.25)
    np.testing.assert_array_equal(arrays["g.y"][2:], -2 * arrays["t3.y"][1:-1])


def test_every_scalar_fmi3_type_is_set_and_read(tmp_path, types3):
    text = f"""\
        stop_time: 0.5
        step_size: 0.1
        components:
          t3: {{fmu: {types3}, start: {{u: 1.5, count_start: 40, label: eel, mode: 1}}}}
        """
    with Execution.from_scenario(write_scenario(tmp_path, text, {})) as execution:
        execution.run()
        assert execution.get("t3.count") == 45
        assert execution.get("t3.echo") == "eel"
        assert execution.get("t3.positive") is True
        assert execution.get("t3.mode") == 1
        execution.reset({"t3.mode": 2, "t3.enabled": True, "t3.label": "carp", "t3.count_start": -3})
        execution.run()
        assert execution.get("t3.y") == -3.0 + 0.5
        assert (execution.get("t3.count"), execution.get("t3.echo")) == (2, "carp")
        assert execution.get("t3.positive") is False


def test_fmi3_integer_ranges_and_types_are_checked(tmp_path, capsys, types3):
    err = refused(tmp_path, capsys, {"T": types3}, """\
        components:
          t3: {fmu: $T, start: {count_start: 3000000000, mode: 1.5, label: 3}}
        outputs: [t3.count]
        """)
    assert "t3.count_start = 3000000000 is above its declared maximum 2147483647" in err  # exact
    assert "t3.mode is an Enumeration; 1.5 is not whole" in err
    assert "t3.label is a String; 3 is a number" in err
    assert "3 problems" in err  # t3.count, an Int32, is recorded (issue 9)


def test_the_orchestrator_equals_fmpy_on_an_fmi3_fmu(tmp_path, types3):
    text = f"""\
        stop_time: 1.0
        step_size: 0.1
        components:
          t3: {{fmu: {types3}, start: {{u: 0.75, gain: 4, enabled: true}}}}
        outputs: [t3.y]
        """
    ours = run(text)
    theirs = fmpy.simulate_fmu(str(types3), stop_time=1.0, step_size=0.1, output_interval=0.1,
                               start_values={"u": 0.75, "gain": 4.0, "enabled": True}, output=["y"])
    np.testing.assert_array_equal(ours["time"], theirs["time"])
    np.testing.assert_array_equal(ours["t3.y"], theirs["y"])


def test_an_fmi3_fmu_that_asks_to_end_stops_the_run_as_completed(tmp_path, types3, capsys):
    text = f"""\
        stop_time: 1.0
        step_size: 0.1
        components:
          t3: {{fmu: {types3}, start: {{u: 1, stop_at: 0.3}}}}
        outputs: [t3.y]
        """
    scenario = write_scenario(tmp_path, text, {})
    with Execution.from_scenario(scenario) as execution:
        execution.run()
        assert execution.ended_by == ("t3", pytest.approx(0.3))
        assert execution.step_count == 3
        assert len(execution.recorder.arrays()["time"]) == 4
        with pytest.raises(Exception, match="ended the simulation"):
            execution.step()
        execution.reset()
        assert execution.ended_by is None
        execution.run_for(0.2)
        assert execution.step_count == 2
    capsys.readouterr()
    assert main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["end_time"] == pytest.approx(0.3)
    (note,) = summary["notes"]
    assert note.startswith("component 't3' ended the simulation at t = 0.3 s")
    assert f"  note: {note}\n" in capsys.readouterr().out  # the console says it too


def test_fmi3_calls_are_traced_and_logged(tmp_path, types3):
    lines = []
    text = f"""\
        stop_time: 0.2
        step_size: 0.1
        components:
          t3: {{fmu: {types3}, start: {{u: 2}}}}
        """
    traced = run(textwrap.dedent(text), fmi_call_logger=lines.append)
    assert traced["t3.y"][-1] == 4.0
    assert any(line.startswith("fmi3DoStep") for line in lines)
    assert any(line.startswith("fmi3GetFloat64") for line in lines)


# --- what the master refuses ------------------------------------------------------------------
def refused(tmp_path, capsys, fmus: dict, body: str) -> str:
    scenario = write_scenario(tmp_path, "stop_time: 1.0\nstep_size: 0.1\n" + textwrap.dedent(body), fmus)
    assert main(["validate", str(scenario)]) == 2
    return capsys.readouterr().err


TYPED3 = """\
    <Float32 name="f_in" valueReference="1" causality="input" start="0"/>
    <Float32 name="f_small" valueReference="2" causality="input" start="0" min="-1" max="1"/>
    <Enumeration name="choice" valueReference="3" causality="input" declaredType="Option" start="1"/>
    <Enumeration name="narrow" valueReference="4" causality="input" declaredType="Option" start="1"
                 max="1"/>"""
OPTIONS = """<TypeDefinitions><EnumerationType name="Option">
    <Item name="Option 1" value="1"/><Item name="Option 2" value="2"/><Item name="far" value="7"/>
    </EnumerationType></TypeDefinitions>"""


def test_validate_refuses_float32_overflow_and_undeclared_enumeration_values(tmp_path, capsys):
    fmu = description_only_fmu(tmp_path, "Typed3", TYPED3, OPTIONS)
    scenario = write_scenario(tmp_path, """\
        stop_time: 1.0
        step_size: 0.1
        components:
          a: {fmu: $A, start: {f_in: 1e40, choice: 3, narrow: far, f_small: 0.5}}
        events:
          - {at: 0.5, set: {a.f_in: -3.5e38, a.choice: Option 3, a.f_small: 2}}
          - {at: 0.6, set: {a.f_in: 3.4e38, a.choice: Option 2}}
        """, {"A": fmu})
    assert main(["validate", str(scenario), "--set", "a.f_in=4e38", "--set", "a.choice=far"]) == 2
    err = capsys.readouterr().err
    assert ("s.yaml:4: a.f_in = 1e+40 is outside Float32's range (-3.40282e+38 to 3.40282e+38)"
            in err)
    assert "s.yaml:6: a.f_in = -3.5e+38 is outside Float32's range" in err
    assert "s.yaml: a.f_in = 4e+38 is outside Float32's range" in err  # --set
    assert ("s.yaml:4: a.choice = 3 is not an item of its enumeration type; its items: "
            "'Option 1' (1), 'Option 2' (2), 'far' (7)") in err
    assert "a.choice = Option 3: cannot read 'Option 3' as a number" in err
    assert "(nor one of its items: 'Option 1' (1), 'Option 2' (2), 'far' (7))" in err
    assert "s.yaml:4: a.narrow = 7 is above its declared maximum 1" in err  # the item, by name
    assert "s.yaml:6: a.f_small = 2 is above its declared maximum 1" in err
    assert "8 problems" in err  # and no binary; 3.4e38, Option 2, far by --set, f_small 0.5 are fine


def test_an_enumeration_is_set_by_its_item_name(tmp_path, types3):
    text = f"""\
        stop_time: 0.2
        step_size: 0.1
        components:
          t3: {{fmu: {types3}, start: {{u: 1.5, mode: negate}}}}
        events:
          - {{at: 0.1, set: {{t3.u: 2}}}}
        """
    with Execution.from_scenario(write_scenario(tmp_path, text, {})) as execution:
        execution.run()
        assert (execution.get("t3.mode"), execution.get("t3.y")) == (2, -4.0)
        execution.reset({"t3.mode": "scale"})
        execution.run()
        assert (execution.get("t3.mode"), execution.get("t3.y")) == (1, 4.0)


def test_validate_refuses_fmi3_clocks(tmp_path, capsys):
    fmu = description_only_fmu(tmp_path, "Clocks3", """\
        <Clock name="tick" valueReference="1" causality="input" intervalVariability="triggered"/>
        <Float64 name="y" valueReference="2" causality="output" variability="discrete" clocks="1"/>""")
    err = refused(tmp_path, capsys, {"C": fmu}, "components: {c: {fmu: $C}}\n")
    assert "variable 'tick'" in err and "is a Clock" in err
    assert "variable 'y'" in err and "is clocked" in err


def test_validate_refuses_lossy_and_binary_connections_and_a_missing_binary(tmp_path, capsys, types3):
    fmu = description_only_fmu(tmp_path, "Narrow3", """\
        <Float32 name="f" valueReference="1" causality="output"/>
        <Binary name="b" valueReference="2" causality="output"/>
        <Float32 name="f_in" valueReference="3" causality="input" start="0"/>
        <Int16 name="i_in" valueReference="4" causality="input" start="0"/>
        <Int64 name="j_in" valueReference="5" causality="input" start="0"/>""")
    err = refused(tmp_path, capsys, {"N": fmu, "T": types3}, """\
        components: {n: {fmu: $N}, t: {fmu: $T}}
        connections: [n.f -> t.u, n.b -> t.u, t.y -> n.f_in, t.count -> n.i_in, t.count -> n.j_in]
        """)
    assert "n.f -> t.u" not in err  # Float32 to Float64 is exact
    assert "n.b -> t.u: a Binary output cannot drive a Float64 input without loss" in err
    assert "t.y -> n.f_in: a Float64 output cannot drive a Float32 input without loss" in err
    assert "t.count -> n.i_in: an Int32 output cannot drive an Int16 input without loss" in err
    assert "t.count -> n.j_in" not in err
    assert ("component 'n': Narrow3.fmu has no binary for this platform, x86_64-linux (no "
            "binaries/x86_64-linux/Narrow3.so); it has binaries for: none") in err
    assert "Traceback" not in err and "fmi3Error" not in err  # never instantiated


def test_an_unknown_built_in_lists_the_known_ones(tmp_path, capsys):
    err = refused(tmp_path, capsys, {}, "components: {c: {fmu: fmi3/NoSuchCPG}}\n")
    assert "not a built-in component either (known: NACPG" in err


# --- SSP --------------------------------------------------------------------------------------
def test_export_ssp_writes_an_fmi3_component_and_warns_about_libcosim(tmp_path, fixture_fmus, types3):
    text = """\
        stop_time: 1.0
        components:
          src: {fmu: $OrchSine}
          t3: {fmu: $OrchTypes3, start: {count_start: 4, mode: 2, label: eel}}
        connections: [src.y -> t3.u]
        """
    system = resolve(load_scenario(write_scenario(tmp_path, text, {**fixture_fmus, "OrchTypes3": types3})))
    try:
        warnings = export_ssp(system, tmp_path / "s.ssp")
    finally:
        system.close()
    assert any("t3: FMI 3.0" in warning and "libcosim" in warning for warning in warnings)
    with zipfile.ZipFile(tmp_path / "s.ssp") as package:
        root = ET.fromstring(package.read("SystemStructure.ssd"))
        assert "resources/OrchTypes3.fmu" in package.namelist()
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    component = root.find(".//ssd:Component[@name='t3']", ns)
    assert component.get("type") == "application/x-fmu-sharedlibrary"
    values = {p.get("name"): (p[0].tag.split("}")[1], p[0].get("value"))
              for p in component.iterfind(".//ssv:Parameter", ns)}
    assert values == {"count_start": ("Integer", "4"), "mode": ("Integer", "2"), "label": ("String", "eel")}


# --- the project's native FMI 3.0 FMUs ----------------------------------------------------------
def test_the_native_fmi3_cpg_equals_fmpy(fmi3_dir):
    text = """\
        stop_time: 2.0
        step_size: 0.01
        components:
          cpg: {fmu: fmi3/NACPG, start: {A_1: 0.2, omega: 5.0}}
        outputs: [cpg.theta_1, cpg.theta_4]
        """
    ours = run(textwrap.dedent(text), fmi3_dir)
    theirs = fmpy.simulate_fmu(str(fmi3_dir / "fmi3" / "NACPG.fmu"), stop_time=2.0, step_size=0.01,
                               output_interval=0.01, start_values={"A_1": 0.2, "omega": 5.0},
                               output=["theta_1", "theta_4"])
    for name in ("theta_1", "theta_4"):
        np.testing.assert_array_equal(ours[f"cpg.{name}"], theirs[name])


@pytest.mark.parametrize(("cpg", "fish"), [("fmi3/NACPG", "RoboticFish"), ("NACPG", "fmi3/RoboticFish"),
                                           ("fmi3/NACPG", "fmi3/RoboticFish")])
def test_mixed_fmi_versions_equal_the_fmi2_run_bit_for_bit(fmi3_dir, cpg, fish):
    reference = run(PAPER.format(cpg="NACPG", fish="RoboticFish"), fmi3_dir)
    mixed = run(PAPER.format(cpg=cpg, fish=fish), fmi3_dir)
    assert reference.keys() == mixed.keys()
    for name in reference:
        np.testing.assert_array_equal(mixed[name], reference[name], err_msg=name)


def test_outputs_of_every_type_are_recorded_when_every_output_is(types3, caplog):
    arrays = run(f"""\
        stop_time: 0.2
        step_size: 0.1
        components:
          t3: {{fmu: {types3}}}
        """)
    assert arrays["t3.count"].tolist() == [0, 1, 2] and arrays["t3.count"].dtype == np.int32
    assert arrays["t3.positive"].dtype == bool and arrays["t3.echo"].tolist() == ["fish"] * 3
    assert not [r for r in caplog.records if "not recorded" in r.getMessage()]
