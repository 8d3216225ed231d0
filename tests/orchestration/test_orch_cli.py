"""`orchestrate run / validate / export-ssp` on test FMUs: files written, problems, faults."""

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from orch_fixtures import SINE_GAIN, write_scenario

from nacpg_cosim.orchestration import cli
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario

pytestmark = pytest.mark.integration

SCENARIO = SINE_GAIN
SCENARIOS = Path(__file__).parents[2] / "scenarios"


def read_csv(path):
    with open(path) as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def test_run_writes_timeseries_summary_and_plots(tmp_path, fixture_fmus, capsys):
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    out = tmp_path / "out"
    status = cli.main(["run", str(scenario), "--results", str(out), "--set", "g.k=2",
                       "--set", "src.amplitude=90 deg", "--stop-time", "0.5"])
    assert status == 0
    header, table = read_csv(out / "timeseries.csv")
    assert header == ["time", "src.y", "g.y", "g.integral"]
    assert table.shape == (51, 4) and table[-1, 0] == 0.5
    np.testing.assert_allclose(table[:, 1], np.pi / 2 * np.sin(2 * np.pi * table[:, 0]),
                               atol=1e-14)
    np.testing.assert_array_equal(table[1:, 2], 2 * table[:-1, 1])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["failure"] is None
    assert summary["steps"] == 50 and summary["end_time"] == 0.5
    assert summary["real_time_factor"] > 1 and summary["wall_time_s"] > 0
    assert summary["metrics"] == {}
    assert (out / "outputs.png").stat().st_size > 10_000
    captured = capsys.readouterr()
    assert "sine-gain: 50 steps to t = 0.5 s" in captured.out
    assert captured.err == ""  # no progress bar when stderr is not a terminal


def test_a_terminal_gets_a_progress_bar_with_an_eta(tmp_path, fixture_fmus, capsys, monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    assert cli.main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 0
    bar = capsys.readouterr().err
    assert "100/100" in bar and "<00:00" in bar and "step/s" in bar


def test_the_console_script_reports_problems_with_status_2(tmp_path):
    (tmp_path / "m.yaml").write_text("name: x\nstop_time: [1\n")
    result = subprocess.run([str(Path(sys.executable).parent / "orchestrate"), "validate",
                             str(tmp_path / "m.yaml")], capture_output=True, text=True)
    assert result.returncode == 2 and "m.yaml:3: malformed YAML" in result.stderr


def test_bad_scenarios_report_every_problem_with_its_line_and_write_nothing(
        tmp_path, fixture_fmus, capsys):
    bad = textwrap.dedent("""\
        name: bad
        stop_time: 1.0
        step_size: 0.01
        components:
          src:
            fmu: $OrchSine
            start: {amplitude: 200, omega: 10 deg, nope: 1}
          g: {fmu: $OrchGain}
          ghost: {fmu: missing/Nothing.fmu}
          slow: {fmu: $OrchSlow20}
          src2: {fmu: $OrchSine, start: {amplitude: 50}}
        connections:
          - src.y -> g.y
          - g.u -> src.t
          - src.t -> g.u
          - zzz.a -> g.u
        events:
          - {at: 0.505, set: {g.k: 1}}
        outputs: [g.nothing]
        results: $out
        """)
    out = tmp_path / "never"
    scenario = write_scenario(tmp_path, bad, {**fixture_fmus, "out": out})
    for command in ("run", "validate"):
        assert cli.main([command, str(scenario), "--set", "g.k=abc"]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert lines[0].endswith("15 problems:")
        expected = {
            7: ["above its declared maximum 100", "unit 'deg' does not fit the variable's unit "
                "'rad/s'", "has no variable 'nope'"],
            9: ["FMU file not found"],
            10: ["declares a 0.02 s step"],
            11: ["the FMU refused the start value src2.amplitude = 50: [Error] amplitude = 50.0 "
                 "is outside [0, 10]; refused"],
            13: ["connection to g.y, which is an output, not an input"],
            14: ["connection from g.u, which is an input, not an output",
                 "connection to src.t, which is an output", "unit mismatch: g.u is in rad but "
                 "src.t is in s"],
            15: ["unit mismatch: src.t is in s but g.u is in rad"],
            16: ["unknown component 'zzz'"],
            18: ["not on the 0.01 s step grid"],
            19: ["has no variable 'nothing'"],
        }
        for line, fragments in expected.items():
            reported = [text for text in lines if f"s.yaml:{line}: " in text]
            assert len(reported) == len(fragments), (line, reported)
            for fragment in fragments:
                assert any(fragment in text for text in reported), (line, fragment)
        assert any("g.k = abc: cannot read 'abc' as a number" in text for text in lines)
    assert not out.exists()


def test_the_files_own_problems_and_the_fmus_are_reported_together(tmp_path, fixture_fmus, capsys):
    """A stray key and an unknown algorithm are the file's problems; unknown variables (a start
    value, a connection's end, an output) and an unknown unit are found against the FMUs: one
    run of validate names all six. Without readable times only the file's are."""
    text = """\
        name: mixed
        stop_time: {stop}
        algorithm: jacobbi
        colour: blue
        components:
          src: {{fmu: $OrchSine, start: {{A_9: 1, omega: 1 Hzz}}}}
          g: {{fmu: $OrchGain}}
        connections: [src.y -> g.nope]
        outputs: [g.y.z]
        """
    scenario = write_scenario(tmp_path, text.format(stop="1.0"), fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[0].endswith("6 problems:")
    for line, fragment in ((3, "algorithm 'jacobbi'"), (4, "unknown key 'colour'"), (6, "has no variable 'A_9'"),
                           (6, "1 Hzz"), (8, "has no variable 'nope'"), (9, "has no variable 'y.z'")):
        assert any(f"s.yaml:{line}: " in row and fragment in row for row in err.splitlines()), (line, fragment)
    scenario = write_scenario(tmp_path, text.format(stop="soon"), fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "stop_time" in err and "A_9" not in err  # the FMUs are not asked without the times


def test_a_start_value_of_a_connected_input_is_accepted_with_a_warning(tmp_path, fixture_fmus, caplog):
    """The connection sets that input at initialization: its start value would be lost unsaid."""
    scenario = write_scenario(tmp_path, SCENARIO.replace("start: {k: 3}", "start: {k: 3, u: 2}"), fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 0
    assert "g.u is driven by a connection, which replaces its start value at initialization" in caplog.text


def test_malformed_yaml_and_a_missing_file_exit_2(tmp_path, capsys):
    (tmp_path / "m.yaml").write_text("name: x\nstop_time: [1\n")
    assert cli.main(["validate", str(tmp_path / "m.yaml")]) == 2
    assert "m.yaml:3: malformed YAML" in capsys.readouterr().err
    assert cli.main(["run", str(tmp_path / "absent.yaml")]) == 2
    assert "cannot read the scenario" in capsys.readouterr().err


def test_validate_accepts_a_good_scenario(tmp_path, fixture_fmus, capsys):
    assert cli.main(["validate", str(write_scenario(tmp_path, SCENARIO, fixture_fmus))]) == 0
    assert "OK: 2 components, 1 connection, 0 events, 3 outputs, 100 steps" in \
        capsys.readouterr().out
    assert not (tmp_path / "results").exists()


def test_an_fmu_failing_mid_run_keeps_the_results_so_far(tmp_path, fixture_fmus, capsys):
    text = SCENARIO.replace("outputs: [src.y, g.y, g.integral]\n", textwrap.dedent("""\
          - g.y -> brittle.u
        outputs: [src.y, brittle.y]
        """)).replace("components:\n", "components:\n  brittle: {fmu: $OrchFail, start: "
                                       "{fail_at: 0.42}}\n")
    out = tmp_path / "out"
    assert cli.main(["run", str(write_scenario(tmp_path, text, fixture_fmus)),
                     "--results", str(out)]) == 1
    err = capsys.readouterr().err
    assert "component 'brittle': fmi2DoStep returned fmi2Discard at t = 0.42 s" in err
    assert "simulated breakdown at t = 0.42 s" in err
    _, table = read_csv(out / "timeseries.csv")
    assert table.shape == (43, 3) and table[-1, 0] == 0.42
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["end_time"] == 0.42
    failure = summary["failure"]
    assert (failure["component"], failure["time"], failure["status"]) == \
        ("brittle", 0.42, "fmi2Discard")
    assert any("simulated breakdown" in line for line in failure["log"])


def test_ctrl_c_keeps_the_results_so_far(tmp_path, fixture_fmus, monkeypatch):
    original = Execution.step

    def interrupted(self, count=1):
        if self.step_count >= 30:
            raise KeyboardInterrupt
        original(self, count)

    monkeypatch.setattr(Execution, "step", interrupted)
    out = tmp_path / "out"
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)),
                     "--results", str(out)]) == 130
    _, table = read_csv(out / "timeseries.csv")
    assert len(table) == 31 and table[-1, 0] == 0.3
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"


def test_export_ssp_runs_the_same_trajectory_in_fmpy_and_libcosim(tmp_path, fixture_fmus):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    package = tmp_path / "sine-gain.ssp"
    assert cli.main(["export-ssp", str(scenario), str(package)]) == 0
    assert sorted(zipfile.ZipFile(package).namelist()) == [
        "SystemStructure.ssd", "resources/OrchGain.fmu", "resources/OrchSine.fmu",
        "resources/start.ssv"]
    with Execution.from_scenario(scenario) as execution:
        execution.run()
        ours = execution.recorder.arrays()

    start = read_ssd(str(package)).system.parameterBindings[0].parameterValues[0]
    fmpy_result = simulate_ssp(str(package), stop_time=1.0, step_size=0.01, parameter_set=start)
    # fmpy labels each row with the time the step started; its values are those after it.
    for name in ("src.y", "g.y", "g.integral"):
        np.testing.assert_allclose(fmpy_result[name][:100], ours[name][1:101], rtol=0, atol=1e-12)

    cosim = CosimExecution.from_ssp_file(str(package))
    observer = CosimObserver.create_last_value()
    cosim.add_observer(observer)
    index = {info.name.decode(): info.index for info in cosim.slave_infos()}
    references = {name: {v.name.decode(): v.reference for v in cosim.slave_variables(i)}
                  for name, i in index.items()}
    theirs = {"src.y": [], "g.y": []}
    for _ in range(100):
        assert cosim.step(1)
        for key in theirs:
            component, variable = key.split(".")
            theirs[key] += observer.last_real_values(index[component],
                                                     [references[component][variable]])
    for key, values in theirs.items():
        np.testing.assert_allclose(values, ours[key][1:], rtol=0, atol=1e-12)


def test_example_lists_the_shipped_scenarios_and_copies_one(tmp_path, capsys):
    assert cli.main(["example"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in listed] == sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    assert cli.main(["example", "paper-initial-gait", "--out", str(tmp_path)]) == 0
    copy = tmp_path / "paper-initial-gait.yaml"
    assert capsys.readouterr().out.strip() == str(copy)
    assert copy.read_bytes() == (SCENARIOS / copy.name).read_bytes()
    assert cli.main(["example", "paper-initial-gait.yaml", "--out", str(tmp_path)]) == 2  # never overwrites
    assert "exists" in capsys.readouterr().err
    assert cli.main(["example", "fig99"]) == 2
    assert "no example scenario 'fig99'; known: fig2c-hopf" in capsys.readouterr().err


def test_an_output_path_inside_a_file_is_refused_naming_it(tmp_path, fixture_fmus, capsys):
    """build, example, export-ssp and sweep exit 2 naming the path they cannot write, no traceback,
    and leave the file in the way as it was."""
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    blocker = tmp_path / "file"
    blocker.write_text("mine\n")
    commands = {"build": ["build", "--out", str(blocker), "NACPG"],
                "example": ["example", "paper-initial-gait", "--out", str(blocker)],
                "export-ssp": ["export-ssp", str(scenario), str(blocker / "s.ssp")]}
    for command, argv in commands.items():
        assert cli.main(argv) == 2, command
        assert f"orchestrate {command}: cannot write {blocker}" in capsys.readouterr().err
    sweep = blocker / "sweep"
    assert cli.main(["sweep", str(scenario), "--vary", "src.amplitude=0.1..0.5:2", "--out", str(sweep)]) == 2
    assert f"s.yaml: the sweep's folder {sweep} cannot be written: Not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "mine\n"


def test_a_bound_names_its_unit_but_not_the_unit_one(fmu_dir, capsys):
    """Ratios declare unit '1': '5 1 is above its declared maximum 1 1' would read as four numbers."""
    assert cli.main(["validate", str(SCENARIOS / "paper-initial-gait.yaml"), "--fmu-dir", str(fmu_dir),
                     "--set", "cpg.h_a_1=5", "--set", "cpg.A_1=-1"]) == 2
    err = capsys.readouterr().err
    assert "cpg.h_a_1 = 5 is above its declared maximum 1\n" in err
    assert "cpg.A_1 = -1 rad is below its declared minimum 0 rad\n" in err


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda path: path.stem)
def test_a_shipped_scenario_leaves_its_folder_to_the_default_so_a_set_variant_gets_its_own(path):
    """A ``results:`` key would win over the default, and ``--set cpg.scheme=paper`` would
    overwrite the plain run's results/<name> instead of writing results/<name>-set-<digest>."""
    scenario = load_scenario(path)
    assert scenario.results is None
    assert cli.default_folder(scenario.name, ()) == Path("results") / path.stem
    assert cli.default_folder(scenario.name, ("cpg.scheme=paper",)).name.startswith(f"{path.stem}-set-")


@pytest.mark.parametrize("command", ["orchestrate", "cpg-rl"])
def test_version(command):
    result = subprocess.run([str(Path(sys.executable).with_name(command)), "--version"],
                            capture_output=True, text=True, check=True)
    assert result.stdout.split() == [command, metadata.version("nacpg-cosim")]


def test_bounded_input_on_the_command_line_and_in_the_file_exits_2(tmp_path, fixture_fmus, capsys):
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    assert cli.main(["validate", str(scenario), "--stop-time", "nan", "--set", "nope.k=1",
                     "--set", "g.k=10 deg", "--set", "src.amplitude=true"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[0].endswith("4 problems:")
    for fragment in ("--stop-time nan is not a finite number",
                     "--set nope.k=1: unknown component 'nope' (components: src, g)",
                     "g.k = 10 deg: unit 'deg' on a variable that declares no unit",
                     "src.amplitude = true: cannot read 'true' as a number"):
        assert fragment in err, fragment
    assert cli.main(["validate", str(scenario), "--stop-time", "1e300"]) == 2
    assert "stop_time 1e+300 is 1e+302 steps of 0.01 s after start_time 0; at most 1e+09 steps" in \
        capsys.readouterr().err
    tiny = write_scenario(tmp_path, SCENARIO.replace("stop_time: 1.0", "stop_time: 1.0\nstep_size: 1e-10"),
                          fixture_fmus)
    assert cli.main(["validate", str(tiny)]) == 2
    assert "s.yaml:2: stop_time 1 is 1e+10 steps of 1e-10 s" in capsys.readouterr().err
    (tmp_path / "latin1.yaml").write_bytes(b"name: x\n# caf\xe9\nstop_time: 1\n")
    assert cli.main(["validate", str(tmp_path / "latin1.yaml")]) == 2
    assert "latin1.yaml:2: not UTF-8 text: byte 0xe9 at offset 13" in capsys.readouterr().err


def test_a_billion_steps_validate_without_allocating_them(tmp_path, fixture_fmus, capsys):
    scenario = write_scenario(tmp_path, SCENARIO.replace("stop_time: 1.0", "stop_time: 1e7"), fixture_fmus)
    assert cli.main(["validate", str(scenario)]) == 0
    assert "1000000000 steps of 0.01 s" in capsys.readouterr().out


def test_a_results_path_that_cannot_be_a_folder_is_refused_before_any_step(tmp_path, fixture_fmus, capsys,
                                                                          monkeypatch):
    monkeypatch.setattr(Execution, "initialize", lambda self: pytest.fail("initialized"))
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    (tmp_path / "file").write_text("mine\n")
    assert cli.main(["run", str(scenario), "--results", str(tmp_path / "file")]) == 2
    assert f"s.yaml: the results folder {tmp_path / 'file'} is a file" in capsys.readouterr().err
    assert cli.main(["run", str(scenario), "--results", str(tmp_path / "file" / "out")]) == 2
    assert f"the results folder {tmp_path / 'file' / 'out'} cannot be written: Not a directory" in \
        capsys.readouterr().err
    assert (tmp_path / "file").read_text() == "mine\n"


def earlier_run(folder):
    folder.mkdir()
    for name in ("timeseries.csv", "summary.json", "speeds.png", "notes.txt"):
        (folder / name).write_text('{"status": "completed"}\n')


def test_an_earlier_runs_files_are_removed_and_a_failed_write_says_so(tmp_path, fixture_fmus, capsys,
                                                                     monkeypatch):
    out = tmp_path / "out"
    earlier_run(out)

    def full(arrays, folder):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("nacpg_cosim.orchestration.results.write_plots", full)
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 1
    assert f"orchestrate run: writing the results in {out} failed: [Errno 28] No space left on device" in \
        capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [".orchestrate-run.lock", "notes.txt", "summary.json",
                                                     "timeseries.csv"]
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    _, table = read_csv(out / "timeseries.csv")
    assert table.shape == (101, 4)


def test_an_interrupt_while_writing_leaves_whole_rows_and_a_summary_saying_so(tmp_path, fixture_fmus, capsys,
                                                                            monkeypatch):
    out = tmp_path / "out"
    earlier_run(out)
    savetxt = np.savetxt

    def cut(handle, table, **kwargs):
        savetxt(handle, table[:10], **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savetxt", cut)
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 130
    assert f"interrupted while writing the results; what was written is in {out}" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [".orchestrate-run.lock", "notes.txt", "summary.json",
                                                     "timeseries.csv"]
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert (out / "timeseries.csv").read_text() == "time,src.y,g.y,g.integral\n"


def test_a_second_run_into_a_folder_in_use_is_refused_naming_the_first(tmp_path, fixture_fmus, capsys):
    from nacpg_cosim.orchestration.results import prepare_folder

    out, scenario = tmp_path / "out", write_scenario(tmp_path, SCENARIO, fixture_fmus)
    with prepare_folder(out, "`orchestrate run first.yaml`"):
        assert cli.main(["run", str(scenario), "--results", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"the results folder {out} is in use by `orchestrate run first.yaml` (pid {os.getpid()}, " \
               "started " in err and "give another folder (--results)" in err
        assert not (out / "timeseries.csv").exists()
    assert cli.main(["run", str(scenario), "--results", str(out)]) == 0  # released on exit
    assert "`orchestrate run " in (out / ".orchestrate-run.lock").read_text()
    assert cli.main(["run", str(scenario), "--results", str(out)]) == 0


def test_sigterm_is_handled_as_ctrl_c_with_status_143(tmp_path, fixture_fmus, monkeypatch, sigint):
    original = Execution.step

    def terminated(self, count=1):
        if self.step_count >= 30:
            os.kill(os.getpid(), signal.SIGTERM)
        original(self, count)

    monkeypatch.setattr(Execution, "step", terminated)
    out = tmp_path / "out"
    handler = signal.getsignal(signal.SIGTERM)
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 143
    assert signal.getsignal(signal.SIGTERM) is handler
    _, table = read_csv(out / "timeseries.csv")
    assert len(table) == 31 and table[-1, 0] == 0.3  # stopped after the step in progress
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert signal.getsignal(signal.SIGINT) is sigint


def started_stepping(out: Path, process: subprocess.Popen, deadline: float = 120.0) -> None:
    """Wait until ``process`` has written its first batch of rows (it is stepping), however slow
    the machine is to start it."""
    waited = time.monotonic()
    table = out / "timeseries.csv"
    while not (table.exists() and table.stat().st_size > 4096):
        assert process.poll() is None and time.monotonic() - waited < deadline, "the run never started stepping"
        time.sleep(0.05)


def test_a_sigterm_while_stepping_writes_the_results_so_far(tmp_path, fixture_fmus):
    scenario = write_scenario(tmp_path, SCENARIO.replace("stop_time: 1.0", "stop_time: 100000"), fixture_fmus)
    out, temporary = tmp_path / "out", tmp_path / "tmp"
    temporary.mkdir()
    orchestrate = str(Path(sys.executable).parent / "orchestrate")
    process = subprocess.Popen([orchestrate, "run", str(scenario), "--results", str(out)], stderr=subprocess.PIPE,
                               text=True, env={**os.environ, "TMPDIR": str(temporary)})
    started_stepping(out, process)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert list(temporary.iterdir()) == []  # the extracted FMUs are removed
    assert "orchestrate run: interrupted at t = " in stderr and "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    _, table = read_csv(out / "timeseries.csv")
    assert summary["status"] == "interrupted" and table[-1, 0] == summary["end_time"] > 0


@pytest.mark.parametrize("argv", [["-v", "run"], ["run", "-v"], ["--fmi-logging", "run"],
                                  ["run", "--fmi-logging", "-v"]])
def test_the_common_options_go_before_or_after_the_command(argv, tmp_path, fixture_fmus, capsys):
    path = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    command = [*argv, str(path), "--results", str(tmp_path / "out")]
    arguments = cli.make_parser().parse_args(command)
    assert (arguments.verbose, arguments.fmi_logging) == ("-v" in argv, "--fmi-logging" in argv)
    assert cli.main(command) == 0
    assert ("[FMI] fmi2DoStep" in capsys.readouterr().err) == ("--fmi-logging" in argv)
