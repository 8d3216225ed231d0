"""Issue 9: every FMI 2.0 type recorded and connected, FMUs without a binary for this platform,
initial states, distinct folders for --set variants, streamed results, killed runs."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import write_scenario

from nacpg_cosim.orchestration import cli
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.observers import CsvStream, TimeSeriesRecorder

pytestmark = pytest.mark.integration

ORCHESTRATE = str(Path(sys.executable).parent / "orchestrate")

TYPES = textwrap.dedent("""\
    name: types2
    stop_time: 2.0
    step_size: 0.5
    algorithm: $algorithm
    components:
      a: {fmu: $OrchTypes2, start: {n_start: 3, state: 5.0}}
      b: {fmu: $OrchTypes2}
    connections: [a.count -> b.n_in, a.flag -> b.flag_in, a.echo -> b.text_in]
    events:
      - {at: 1.0, set: {a.n_in: 2, a.flag_in: true, a.text_in: 'say "hi", ok'}}
    """)


def types_scenario(tmp_path, fixture_fmus, algorithm="jacobi"):
    return write_scenario(tmp_path, TYPES, {**fixture_fmus, "algorithm": algorithm})


def read_rows(path):
    with open(path, newline="") as handle:
        return list(csv.reader(handle))


# --- every FMI 2.0 type -----------------------------------------------------------------------
def test_every_fmi2_type_is_recorded_connected_and_set_by_events(tmp_path, fixture_fmus):
    with Execution.from_scenario(types_scenario(tmp_path, fixture_fmus)) as execution:
        execution.run()
        arrays = execution.recorder.arrays()
        assert execution.get("b.echo") == 'say "hi", ok!!' and execution.get("a.count") == 7
    assert list(arrays)[:4] == ["time", "a.count", "a.flag", "a.echo"]  # the outputs' order
    assert arrays["a.count"].tolist() == [3, 3, 3, 5, 7]  # n_in = 2 from t = 1 s
    assert arrays["b.count"].tolist() == [0, 3, 6, 9, 14]  # Jacobi: a's count before each step
    assert arrays["a.flag"].dtype == bool and arrays["a.flag"].tolist() == [True] * 3 + [False] * 2
    assert arrays["b.flag"].tolist() == [False] * 4 + [True]
    assert arrays["a.echo"].tolist() == ["!"] * 3 + ['say "hi", ok!'] * 2
    assert arrays["b.echo"].tolist() == ["!!"] * 4 + ['say "hi", ok!!']
    assert arrays["a.mode"].tolist() == [2, 2, 2, 2, 2] and arrays["b.mode"].tolist() == [1, 2, 1, 2, 1]
    np.testing.assert_array_equal(arrays["a.state"], 5.0 + arrays["time"])  # an initial state, set
    np.testing.assert_array_equal(arrays["b.state"], 1.0 + arrays["time"])


def test_gauss_seidel_passes_this_steps_values_of_every_type(tmp_path, fixture_fmus):
    with Execution.from_scenario(types_scenario(tmp_path, fixture_fmus, "gauss-seidel")) as execution:
        execution.run()
        arrays = execution.recorder.arrays()
    assert arrays["b.count"].tolist() == [0, 3, 6, 11, 18]  # a's count after the same step
    assert arrays["b.echo"].tolist()[-2:] == ['say "hi", ok!!'] * 2


def test_the_csv_holds_every_type_in_its_column_and_validate_lists_them(tmp_path, fixture_fmus, capsys):
    scenario = types_scenario(tmp_path, fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert "10 outputs" in out
    assert ("recorded: a.count (Integer), a.flag (Boolean), a.echo (String), a.mode (Enumeration), "
            "a.state (Real), b.count") in out
    assert cli.main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 0
    rows = read_rows(tmp_path / "out" / "timeseries.csv")
    assert rows[0] == ["time", "a.count", "a.flag", "a.echo", "a.mode", "a.state",
                       "b.count", "b.flag", "b.echo", "b.mode", "b.state"]
    assert rows[-1] == ["2", "7", "0", 'say "hi", ok!', "2", "7", "14", "1", 'say "hi", ok!!', "1", "3"]
    assert '"say ""hi"", ok!"' in (tmp_path / "out" / "timeseries.csv").read_text()  # quoted, valid
    assert all(len(row) == 11 for row in rows)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["outputs"] == rows[0][1:]


def test_lossy_connections_and_bad_values_of_every_type_are_named(tmp_path, fixture_fmus, capsys):
    scenario = write_scenario(tmp_path, """\
        stop_time: 1.0
        components:
          src: {fmu: $OrchSine}
          t: {fmu: $OrchTypes2, start: {n_start: 1.5, count: 2}}
        connections: [src.y -> t.text_in, t.count -> src.omega]
        events:
          - {at: 0.5, set: {t.flag_in: maybe, t.n_in: 3000000000}}
        """, fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    for expected in ("src.y -> t.text_in: a Real output cannot drive a String input without loss",
                     "t.count -> src.omega: an Integer output cannot drive a Real input without loss",
                     "t.n_start is an Integer; 1.5 is not whole",
                     "t.count is a discrete output and cannot be set (only inputs and parameters are)",
                     "t.flag_in is a Boolean; maybe is not true, false, 1 or 0",
                     "t.n_in = 3000000000 is above its declared maximum 2147483647"):
        assert expected in err


# --- an FMU without a binary for this platform --------------------------------------------------
def test_an_fmu_without_a_binary_for_this_platform_is_refused_naming_what_it_has(tmp_path, fixture_fmus):
    moved = tmp_path / "WindowsOnly.fmu"
    with zipfile.ZipFile(fixture_fmus["OrchGain"]) as source, zipfile.ZipFile(moved, "w") as target:
        for item in source.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                target.writestr(item, source.read(item))
        others = sorted({name.split("/")[1] for name in target.namelist() if name.startswith("binaries/")})
    assert "win64" in others
    scenario = write_scenario(tmp_path, """\
        stop_time: 1.0
        components: {g: {fmu: WindowsOnly.fmu, start: {k: 9}}}
        """, {})
    for command in ("validate", "run"):
        result = subprocess.run([ORCHESTRATE, command, str(scenario), "--results", str(tmp_path / "out")]
                                if command == "run" else [ORCHESTRATE, command, str(scenario)],
                                capture_output=True, text=True)
        assert result.returncode == 2, result.stderr
        assert ("component 'g': WindowsOnly.fmu has no binary for this platform, linux64 (no "
                f"binaries/linux64/OrchGain.so); it has binaries for: {', '.join(others)}") in result.stderr
        assert "k = 9 is above its declared maximum 5" in result.stderr  # with every other problem
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


# --- results folders ------------------------------------------------------------------------------
def test_set_variants_get_distinct_default_folders_that_the_run_prints(tmp_path, fixture_fmus, capsys,
                                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = write_scenario(tmp_path, """\
        name: variants
        stop_time: 0.1
        components: {g: {fmu: $OrchGain}}
        """, fixture_fmus)
    folders = []
    for sets in ([], ["g.k=1"], ["g.k=2"], ["g.k=2", "g.u=1"], ["g.u=1", "g.k=2"]):
        assert cli.main(["run", str(scenario), *(f"--set={text}" for text in sets)]) == 0
        printed = capsys.readouterr().out.split("results in ")[1].split()[0]
        folders.append(printed)
        assert (tmp_path / printed / "summary.json").is_file()
    assert folders[0] == "results/variants"
    assert len(set(folders[:4])) == 4 and folders[3] == folders[4]  # the order of --set does not matter
    assert all(folder.startswith("results/variants-set-") for folder in folders[1:])


def test_an_fmu_path_is_relative_to_the_scenario_file_and_a_results_path_to_the_working_directory(
        tmp_path, fixture_fmus, monkeypatch):
    """docs/orchestrate.md's rule: a scenario moves with its FMUs, and writes where it is run."""
    scenarios, work = tmp_path / "scenarios", tmp_path / "work"
    (scenarios / "fmus").mkdir(parents=True)
    work.mkdir()
    (scenarios / "fmus" / "gain.fmu").write_bytes(fixture_fmus["OrchGain"].read_bytes())
    scenario = scenarios / "s.yaml"
    scenario.write_text("name: s\nstop_time: 0.1\ncomponents: {g: {fmu: fmus/gain.fmu}}\nresults: out/s\n")
    monkeypatch.chdir(work)
    assert cli.main(["run", str(scenario)]) == 0
    assert (work / "out" / "s" / "timeseries.csv").is_file()
    assert not (scenarios / "out").exists() and not (work / "fmus").exists()


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_the_results_get_the_permissions_of_any_new_file(tmp_path, fixture_fmus, umask):
    """summary.json is written beside itself and renamed: it must not keep a temporary file's
    owner-only mode, or a colleague (or a CI artifact step) cannot read it."""
    scenario = types_scenario(tmp_path, fixture_fmus)
    previous = os.umask(umask)
    try:
        assert cli.main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 0
    finally:
        os.umask(previous)
    modes = {path.name: path.stat().st_mode & 0o777 for path in (tmp_path / "out").iterdir()}
    assert {"summary.json", "timeseries.csv"} <= set(modes)
    assert set(modes.values()) == {0o666 & ~umask}, modes


def test_the_csv_is_streamed_whole_rows_and_a_killed_run_is_recognised(tmp_path, fixture_fmus):
    scenario = write_scenario(tmp_path, """\
        name: killed
        stop_time: 100000
        components:
          src: {fmu: $OrchSine}
          g: {fmu: $OrchGain}
        connections: [src.y -> g.u]
        """, fixture_fmus)
    out = tmp_path / "out"
    run = subprocess.Popen([ORCHESTRATE, "run", str(scenario), "--results", str(out)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while (not (out / "timeseries.csv").exists() or (out / "timeseries.csv").stat().st_size < 200_000) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        assert json.loads((out / "summary.json").read_text())["status"] == "running"
    finally:
        run.send_signal(signal.SIGKILL)
        run.communicate()
    text = (out / "timeseries.csv").read_text()
    assert len(text) >= 200_000 and text.endswith("\n")  # streamed while running, in whole rows
    rows = read_rows(out / "timeseries.csv")
    assert {len(row) for row in rows} == {5}
    assert float(rows[-1][0]) > 10.0
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    again = subprocess.run([ORCHESTRATE, "run", str(scenario), "--results", str(out), "--stop-time", "0.1"],
                           capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert f"the results folder {out} holds a run that never finished, `orchestrate run " in again.stderr
    assert f"(pid {run.pid}, started " in again.stderr and "its files are replaced" in again.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    assert len(read_rows(out / "timeseries.csv")) == 12


class CutAfter(io.BytesIO):
    """A file that takes ``limit`` bytes, then is interrupted in the middle of a write."""

    def __init__(self, limit: int) -> None:
        super().__init__()
        self.limit = limit

    def write(self, data) -> int:
        room = self.limit - self.tell()
        if len(data) > room:
            super().write(bytes(data[:max(room, 0) // 2]))
            raise KeyboardInterrupt
        return super().write(data)


def test_a_write_cut_midway_leaves_the_csv_on_its_last_whole_row():
    signals = np.zeros(2)
    recorder = TimeSeriesRecorder(signals, [0, 1], ["a.x", "a.y"], capacity=0,
                                  time=lambda steps: 0.0 + steps * 0.25, sink=lambda rows: None)
    handle = CutAfter(limit=80)
    stream = CsvStream(handle, ["a.x", "a.y"])
    recorder.simulation_initialized(0, 0.0)
    for step in range(1, 3):
        signals[:] = (step / 3, -step)
        recorder.step_complete(step, step * 0.25)
    stream(recorder)
    whole = handle.getvalue()
    assert whole.decode().splitlines() == ["time,a.x,a.y", "0,0,0", "0.25,0.33333333333333331,-1",
                                           "0.5,0.66666666666666663,-2"]
    with pytest.raises(KeyboardInterrupt):
        stream(recorder)
    assert handle.getvalue() == whole  # cut back to the last whole row


# --- memory ------------------------------------------------------------------------------------
PEAK = "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); " \
       "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"


def peak_mb(*command: str) -> float:
    """The peak resident memory of ``command``, in a process of its own [MB]."""
    result = subprocess.run([sys.executable, "-c", PEAK, *command], capture_output=True, text=True, check=True)
    return int(result.stdout) / 1024


def test_a_two_hour_run_peaks_within_50_mb_of_a_20_s_one(tmp_path, fmu_dir):
    scenario = tmp_path / "soak.yaml"
    scenario.write_text("name: soak\nstop_time: 7200\ncomponents:\n"
                        "  cpg: {fmu: NACPG, start: {omega: 1 Hz, A_1: 10 deg}}\n")
    base = [ORCHESTRATE, "run", str(scenario), "--fmu-dir", str(fmu_dir)]
    short = peak_mb(*base, "--results", str(tmp_path / "short"), "--stop-time", "20")
    long = peak_mb(*base, "--results", str(tmp_path / "long"))
    rows = sum(1 for _ in open(tmp_path / "long" / "timeseries.csv")) - 1
    assert rows == 720_001  # every 10 ms step of 2 h, 12 columns
    assert long - short < 50, f"2 h: {long:.0f} MB, 20 s: {short:.0f} MB"


# --- DefaultExperiment ---------------------------------------------------------------------------
def test_times_the_scenario_leaves_out_come_from_the_fmus_default_experiment(tmp_path, fixture_fmus, capsys):
    alone = write_scenario(tmp_path, "components: {a: {fmu: $OrchTypes2}}\n", fixture_fmus, "alone.yaml")
    assert cli.main(["validate", str(alone)]) == 0  # stopTime 2, stepSize 0.5
    assert "4 steps of 0.5 s" in capsys.readouterr().out
    with Execution.from_scenario(alone) as execution:
        execution.run()
        assert execution.recorder.arrays()["time"].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    given = write_scenario(tmp_path, "stop_time: 1\ncomponents: {a: {fmu: $OrchTypes2}}\n", fixture_fmus, "given.yaml")
    assert cli.main(["validate", str(given)]) == 0
    assert "2 steps of 0.5 s" in capsys.readouterr().out  # the scenario's stop_time, the FMU's step
    slow = write_scenario(tmp_path, "components: {s: {fmu: $OrchSlow20}}\n", fixture_fmus, "slow.yaml")
    assert cli.main(["validate", str(slow)]) == 0
    assert "50 steps of 0.02 s" in capsys.readouterr().out


def test_fmus_whose_default_experiments_differ_or_are_missing_are_named(tmp_path, fixture_fmus, capsys):
    mixed = write_scenario(tmp_path, """\
        components: {s: {fmu: $OrchSlow20}, t: {fmu: $OrchTypes2}, g: {fmu: $OrchGain, start: {k: 9}}}
        """, fixture_fmus)
    assert cli.main(["validate", str(mixed)]) == 2
    err = capsys.readouterr().err
    assert ("no stop_time is given: the scenario has none and the FMUs' DefaultExperiment stopTimes "
            "differ (s: 1 s, t: 2 s, g: 1 s); give stop_time") in err
    assert "the FMUs' DefaultExperiment stepSizes differ (s: 0.02 s, t: 0.5 s, g: 0.01 s); give step_size" in err
    assert "k = 9 is above its declared maximum 5" in err  # with every other problem
    assert "declares a 0.02 s step" not in err  # nothing checked against a step that is not there


def test_an_fmu_that_declares_no_default_experiment_needs_a_stop_time_and_a_step_in_the_scenario(tmp_path, capsys):
    from orch_fixtures import description_only_fmu

    fmu = description_only_fmu(tmp_path, "Timeless3", '<Float64 name="y" valueReference="1" causality="output"/>')
    scenario = write_scenario(tmp_path, "components: {a: {fmu: $A}}\n", {"A": fmu})
    assert cli.main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert ("no stop_time is given: the scenario has none and no component's FMU declares a "
            "DefaultExperiment stopTime; give stop_time") in err
    assert ("no step_size is given: the scenario has none and no component's FMU declares a "
            "DefaultExperiment stepSize; give step_size") in err
    assert "3 problems" in err and "start_time" not in err  # (and no binary); FMI's default start, 0


# --- units from the FMU ----------------------------------------------------------------------------
UNIT_DEFINITIONS = """\
<UnitDefinitions>
  <Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="rev/min" factor="9.549296585513721"/></Unit>
  <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/><DisplayUnit name="g/cm3" factor="0.001"/></Unit>
  <Unit name="K"><BaseUnit K="1"/><DisplayUnit name="degC" offset="-273.15"/></Unit>
  <Unit name="degF"><BaseUnit K="1" factor="0.5555555555555556" offset="255.3722222222222"/></Unit>
</UnitDefinitions>"""


def unit_starts(tmp_path, start: str):
    from orch_fixtures import description_only_fmu

    from nacpg_cosim.orchestration.scenario_file import load_scenario
    from nacpg_cosim.orchestration.system import check

    fmu = description_only_fmu(tmp_path, "Units3", "\n".join(
        f'<Float64 name="{name}" valueReference="{k}" causality="parameter" variability="tunable" start="0"'
        f'{unit}/>' for k, (name, unit) in enumerate([("omega", ' unit="rad/s"'), ("rate", ' unit="1/s"'),
                                                      ("rho", ' unit="kg/m3"'), ("T", ' unit="K"'),
                                                      ("plain", "")])), UNIT_DEFINITIONS)
    scenario = write_scenario(
        tmp_path, f"stop_time: 1\nstep_size: 0.1\ncomponents: {{u: {{fmu: $U, start: {{{start}}}}}}}\n", {"U": fmu})
    system, problems = check(load_scenario(scenario))
    system.close()
    values = {a.variable.name: a.value for a in system.components["u"].start}
    return values, [p.message for p in problems if "no binary" not in p.message]


def test_start_values_convert_with_the_fmus_own_unit_definitions(tmp_path):
    values, problems = unit_starts(tmp_path, "omega: 1 Hz, rate: 2 1/s, rho: 1.2 g/cm3, T: 25 degC")
    assert problems == []
    assert values["omega"] == pytest.approx(2 * np.pi, rel=1e-15)  # the project's convention stays
    assert values["rate"] == 2.0 and values["rho"] == pytest.approx(1200.0, rel=1e-15)
    assert values["T"] == pytest.approx(298.15, rel=1e-15)
    values, problems = unit_starts(tmp_path, "omega: 60 rev/min, T: 77 degF, rho: 1000 kg/m3")
    assert problems == [] and values["rho"] == 1000.0
    assert values["omega"] == pytest.approx(2 * np.pi, rel=1e-15) and values["T"] == pytest.approx(298.15, rel=1e-12)


def test_a_unit_that_does_not_fit_or_is_unknown_or_on_a_unitless_variable_is_refused(tmp_path):
    _, problems = unit_starts(tmp_path, "plain: 1 deg, rho: 1 1/s, T: 1 parsecs, rate: 3 rad/s")
    assert "u.plain = 1 deg: unit 'deg' on a variable that declares no unit; give a bare number" in \
        " ".join(problems)
    assert "u.rho = 1 1/s: unit '1/s' does not fit the variable's unit 'kg/m3'" in problems
    assert "u.rate = 3 rad/s: unit 'rad/s' does not fit the variable's unit '1/s'" in problems
    (unknown,) = [p for p in problems if "parsecs" in p]
    assert unknown.startswith("u.T = 1 parsecs: unknown unit 'parsecs'; known units: rad, deg")
    assert unknown.endswith("N m, W, 1, -, 1/s, K, degC, degF, g/cm3, kg/m3, rev/min")


# --- recording every type exactly ------------------------------------------------------------------
@settings(max_examples=50)
@given(st.floats(width=32, allow_nan=False), st.integers(-2**63, 2**63 - 1), st.integers(0, 2**64 - 1),
       st.booleans(), st.text(st.characters(codec="utf-8", exclude_characters="\r\x00"), max_size=12))
def test_values_of_every_type_are_recorded_and_written_exactly(single, signed, unsigned, flag, text):
    """Float32, Int64, UInt64, Boolean and String columns, as the typed ports hold them."""
    floats, ints, uints = np.array([single], np.float32), np.array([signed], np.int64), np.array([unsigned], np.uint64)
    flags, texts = np.array([flag]), [text]
    recorder = TimeSeriesRecorder(np.zeros(0), [], [], capacity=2,
                                  time=lambda steps: 0.0 + steps * 0.5,
                                  typed=[("f.s", floats, 0), ("f.i", ints, 0), ("f.u", uints, 0),
                                         ("f.b", flags, 0), ("f.t", texts, 0)], booleans=["f.b"])
    recorder.simulation_initialized(0, 0.0)
    arrays = recorder.arrays()
    assert arrays["f.s"].dtype == np.float32 and arrays["f.s"][0] == floats[0]
    assert int(arrays["f.i"][0]) == signed and int(arrays["f.u"][0]) == unsigned
    assert arrays["f.b"].tolist() == [flag] and arrays["f.t"].tolist() == [text]
    handle = io.BytesIO()
    CsvStream(handle, ["f.s", "f.i", "f.u", "f.b", "f.t"])(recorder)
    header, row = list(csv.reader(io.StringIO(handle.getvalue().decode(), newline="")))
    assert header == ["time", "f.s", "f.i", "f.u", "f.b", "f.t"]
    assert np.float32(float(row[1])) == floats[0] and (int(row[2]), int(row[3])) == (signed, unsigned)
    assert row[4] == str(int(flag)) and row[5] == text


def test_export_ssp_types_the_connectors_of_every_type(tmp_path, fixture_fmus):
    import xml.etree.ElementTree as ET

    assert cli.main(["export-ssp", str(types_scenario(tmp_path, fixture_fmus)), str(tmp_path / "s.ssp")]) == 0
    with zipfile.ZipFile(tmp_path / "s.ssp") as package:
        root = ET.fromstring(package.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    connectors = {c.get("name"): c[0].tag.split("}")[1]
                  for c in root.find(".//ssd:Component[@name='b']", ns).iterfind(".//ssd:Connector", ns)}
    assert connectors == {"n_in": "Integer", "flag_in": "Boolean", "text_in": "String", "count": "Integer",
                          "flag": "Boolean", "echo": "String", "mode": "Integer", "state": "Real"}


def test_a_run_whose_initialization_fails_leaves_a_summary_saying_failed(tmp_path, fixture_fmus, capsys,
                                                                          monkeypatch):
    from nacpg_cosim.orchestration.errors import FmuCallError

    def refuse(self, start=()):
        raise FmuCallError("fmi2ExitInitializationMode", 3, "g", 0.0, ["cannot start"])

    monkeypatch.setattr(Execution, "initialize", refuse)
    scenario = write_scenario(tmp_path, "stop_time: 1\ncomponents: {g: {fmu: $OrchGain}}\n", fixture_fmus)
    assert cli.main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 1
    assert "initialization failed: component 'g': fmi2ExitInitializationMode returned fmi2Error" in \
        capsys.readouterr().err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["notes"][0].startswith("initialization failed: ")
