"""Summary plug-ins: the master records what a plug-in asks for and hands it the run; the fish's
plug-in gives the swim metrics and the animation; orchestration/ names no model of the project."""

import ast
import contextlib
import io
import json
import math
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import require_fish, write_scenario
from PIL import Image

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.fish import summary as fish_summary
from nacpg_cosim.orchestration import cli, summaries
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration

ORCHESTRATION = Path(__file__).parents[2] / "orchestration"
SCENARIOS = Path(__file__).parents[2] / "scenarios"
GAIN = """\
    name: gain
    stop_time: 1.0
    components:
      src: {fmu: $OrchSine, start: {amplitude: 0.5, omega: 1 Hz}}
      g: {fmu: $OrchGain, start: {k: 3}}
    connections: [src.y -> g.u]
    events: [{at: 0.4, set: {src.amplitude: 2}}]
    outputs: [g.y]
    """


@dataclass(frozen=True)
class InputSummary:
    """A plug-in of another package: the mean input of each OrchGain after the last event, and its gain."""

    entry_names: tuple[str, ...] = ("mean_input", "k")
    objectives: tuple[str, str] | None = None
    file_patterns: tuple[str, ...] = ("inputs-*.txt",)

    def requests(self, system):
        return {name: {"input": (c.source, c.source_variable.name)} for name, spec in system.components.items()
                if spec.model.model_name == "OrchGain"
                for c in system.connections if c.target == name}

    def start(self, request, run):
        return MeanInput(request.component, run)

    def describe(self, entry):
        return f"mean input {entry['mean_input']:.4f}"


class MeanInput:
    """InputSummary's summarizer: keeps a sum, a count and the batches' sizes."""

    def __init__(self, component, run):
        self.component, self.run = component, run
        self.total, self.count, self.end, self.batches = 0.0, 0, None, []

    def add(self, time, arrays):
        after = time >= self.run.event_times[-1]
        self.total += float(np.sum(arrays["input"][after]))
        self.count += int(np.count_nonzero(after))
        self.end = float(time[-1])
        self.batches.append(len(time))

    def entries(self):
        return [{"from": self.run.event_times[-1], "to": self.end, "k": self.run.start_values["k"],
                 "mean_input": self.total / self.count}], ["a note"]

    def write_files(self, folder, alone):
        path = folder / f"inputs-{self.component}.txt"
        path.write_text(f"{sum(self.batches)}\n")
        return [path]


def test_the_master_records_what_a_plugin_asks_and_hands_it_the_run(tmp_path, fixture_fmus):
    scenario = load_scenario(write_scenario(tmp_path, GAIN, fixture_fmus))
    system, plans = summaries.plan_summaries(resolve(scenario), [InputSummary()])
    assert [(c, v.name) for c, v in system.outputs] == [("g", "y"), ("src", "y")]  # src.y added
    with Execution(system, owns_system=True) as execution:
        execution.initialize()
        execution.run()
        arrays = execution.recorder.arrays()
    notes = []
    entries = summaries.summarize(system, plans, arrays, notes)
    time = arrays["time"][arrays["time"] >= 0.4]
    # the sine, of amplitude 2 after the event (the row at 0.4 s is before it), recorded though
    # the scenario records only g.y
    expected = np.mean(np.where(time > 0.4 + 1e-9, 2.0, 0.5) * np.sin(2 * np.pi * time))
    assert entries == {"g": [{"from": 0.4, "to": 1.0, "k": 3.0, "mean_input": pytest.approx(expected, abs=1e-12)}]}
    assert notes == ["g: a note"]


def test_orchestrate_run_takes_its_plugins_from_the_registry(tmp_path, fixture_fmus, capsys, monkeypatch):
    monkeypatch.setattr(summaries, "installed", lambda: (InputSummary(),))
    scenario = write_scenario(tmp_path, GAIN, fixture_fmus)
    out = tmp_path / "out"
    out.mkdir()
    (out / "inputs-old.txt").write_text("an earlier run's file\n")
    assert cli.main(["run", str(scenario), "--results", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"]["g"][0]["k"] == 3.0 and summary["notes"] == ["g: a note"]
    assert summary["outputs"] == ["g.y"]  # timeseries.csv keeps the scenario's outputs
    assert (out / "inputs-g.txt").read_text() == "101\n" and not (out / "inputs-old.txt").exists()
    assert f"g mean input {summary['metrics']['g'][0]['mean_input']:.4f}" in capsys.readouterr().out


class BrokenSummary(InputSummary):
    def start(self, request, run):
        summarizer = MeanInput(request.component, run)
        summarizer.entries = lambda: 1 / 0
        return summarizer


def test_a_failing_plugin_is_a_note_and_the_results_are_written(tmp_path, fixture_fmus, monkeypatch):
    monkeypatch.setattr(summaries, "installed", lambda: (BrokenSummary(), InputSummary()))
    out = tmp_path / "out"
    assert cli.main(["run", str(write_scenario(tmp_path, GAIN, fixture_fmus)), "--results", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["metrics"]["g"][0]["k"] == 3.0  # the other plug-in's
    assert summary["notes"][0] == ("g: the summary plug-in BrokenSummary.entries failed: "
                                   "ZeroDivisionError('division by zero')")
    assert "timeseries.csv" in summary["files"] and (out / "inputs-g.txt").exists()


class MarkingSummary(InputSummary):
    """Marks the component feeding each OrchGain at (k, -k), radius 0.5 m, from the gain's start values."""

    def markers(self, request, run):
        k = run.start_values["k"]
        return {request.variables["input"][0]: [(k, -k, 0.5)]}


class BrokenMarkers(InputSummary):
    def markers(self, request, run):
        return {"src": [(1.0, 2.0)]}  # no radius


def test_a_plugins_markers_reach_the_summarizers_of_the_component_marked(tmp_path, fixture_fmus):
    """MarkingSummary marks src for any plug-in of src (here a second InputSummary of src's own);
    markers that cannot be read are a note, and every summarizer starts all the same."""
    system = resolve(load_scenario(write_scenario(tmp_path, GAIN, fixture_fmus)))

    @dataclass(frozen=True)
    class OfSource(InputSummary):
        def requests(self, system):
            return {"src": {"input": ("src", "y")}}

    _, plans = summaries.plan_summaries(system, [MarkingSummary(), OfSource(), BrokenMarkers()])
    run = summaries.Summaries(system, plans)
    assert [(plan.request.component, summarizer.run.markers) for plan, summarizer
            in zip(plans, run._summarizers)] == [("g", ()), ("src", ((3.0, -3.0, 0.5),)), ("g", ())]
    notes = []
    run.entries(notes)
    assert notes[0].startswith("g: the summary plug-in BrokenMarkers.markers failed: ValueError(")


def test_the_fish_plugin_asks_for_the_pose_joints_and_the_drivers_frequency():
    require_fish()
    system = resolve(load_scenario(SCENARIOS / "fish-initial-gait.yaml"), BuiltinLocator())
    try:
        requests = fish_summary.SwimSummary().requests(system)
    finally:
        system.close()
    assert requests == {"fish": {**{name: ("fish", name) for name in fish_summary.RECORDED},
                                 "omega": ("cpg", "omega")}}
    assert any(isinstance(plugin, fish_summary.SwimSummary) for plugin in summaries.installed())


FISH_RECORDING_ONE_JOINT = """\
    name: short-swim
    stop_time: 2.0
    components:
      cpg: {fmu: NACPG, start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg}}
      fish: {fmu: RoboticFish}
    connections: [cpg.theta_1 -> fish.theta_cmd_1, cpg.theta_2 -> fish.theta_cmd_2,
                  cpg.theta_3 -> fish.theta_cmd_3, cpg.theta_4 -> fish.theta_cmd_4]
    outputs: [cpg.theta_1]
    """


def test_a_fish_run_writes_a_real_time_gif_whatever_it_records(tmp_path, fmu_dir):
    require_fish()
    scenario = write_scenario(tmp_path, FISH_RECORDING_ONE_JOINT, {})
    runs = {}
    for name, options in (("animated", []), ("still", ["--no-animation"])):
        out = tmp_path / name
        assert cli.main(["run", str(scenario), "--results", str(out), "--fmu-dir", str(fmu_dir), *options]) == 0
        runs[name] = json.loads((out / "summary.json").read_text())
    with Image.open(tmp_path / "animated" / "swim.gif") as gif:
        durations = []
        for index in range(gif.n_frames):
            gif.seek(index)
            durations.append(gif.info["duration"])
    assert len(durations) == 2 * 25 and sum(durations) == 2000  # 2 s at 25 frames per second
    assert "swim.gif" in runs["animated"]["files"]
    assert not list((tmp_path / "still").glob("swim*")) and "swim.gif" not in runs["still"]["files"]
    assert runs["animated"]["metrics"] == runs["still"]["metrics"]
    assert runs["still"]["outputs"] == ["cpg.theta_1"]


TWO_FISH = """\
    name: two-fish
    stop_time: 3.0
    components:
      cpg: {fmu: NACPG, start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg}}
      hopf: {fmu: HopfCPG, start: {omega: 2 Hz}}
      fish: {fmu: RoboticFish}
      twin: {fmu: RoboticFish}
    connections: [cpg.theta_1 -> fish.theta_cmd_1, hopf.theta_1 -> twin.theta_cmd_1]
    outputs: [fish.x]
    """


def test_each_fish_gets_its_own_animation_and_its_drivers_period(tmp_path, fmu_dir):
    require_fish()
    out = tmp_path / "out"
    scenario = write_scenario(tmp_path, TWO_FISH, {})
    assert cli.main(["run", str(scenario), "--results", str(out), "--fmu-dir", str(fmu_dir)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [w["period"] for w in summary["metrics"]["fish"]] == [1.0]
    assert [w["period"] for w in summary["metrics"]["twin"]] == [0.5]
    for name in ("swim-fish.gif", "swim-twin.gif"):
        with Image.open(out / name) as gif:
            assert gif.n_frames == 3 * 25
    assert not (out / "swim.gif").exists()


def test_a_run_without_a_fish_writes_no_animation(tmp_path, fixture_fmus):
    out = tmp_path / "out"
    assert cli.main(["run", str(write_scenario(tmp_path, GAIN, fixture_fmus)), "--results", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["metrics"] == {}
    assert not list(out.glob("swim*"))


FORBIDDEN = re.compile(r"RoboticFish|NACPG|HopfCPG|omega")
"""Model and variable names of this project's components."""


def code_names(path: Path) -> list[tuple[int, str]]:
    """The identifiers and string values of a module, without its docstrings (a string standing as
    a statement: a module's, class's or function's, or one after an assignment)."""
    tree = ast.parse(path.read_text())
    docstrings = {id(node.value) for node in ast.walk(tree)
                  if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)}
    found = []
    for node in ast.walk(tree):
        for text in (getattr(node, "id", None), getattr(node, "attr", None), getattr(node, "arg", None),
                     getattr(node, "name", None) if not isinstance(node, ast.alias) else None,
                     node.value if isinstance(node, ast.Constant) and id(node) not in docstrings else None):
            if isinstance(text, str):
                found.append((getattr(node, "lineno", 0), text))
    return found


@pytest.mark.parametrize("path", sorted(ORCHESTRATION.rglob("*.py")),
                         ids=lambda path: str(path.relative_to(ORCHESTRATION)))
def test_the_master_names_no_component_of_the_project(path):
    named = [(line, text) for line, text in code_names(path)
             if FORBIDDEN.search(text) or text in ("cpg", "fish")]
    assert named == []


def test_the_name_check_sees_code_and_not_docstrings(tmp_path):
    module = tmp_path / "m.py"
    module.write_text(textwrap.dedent('''\
        """About the RoboticFish."""
        FISH = "NACPG"
        """The HopfCPG."""
        def f(omega):
            """The omega."""
            return {"fish": omega}
        '''))
    assert sorted(text for _, text in code_names(module) if FORBIDDEN.search(text) or text == "fish") == \
        ["NACPG", "fish", "omega", "omega"]


def fish_entries(time, arrays, events=(), batch=4096):
    """The fish plug-in's windows and notes of rows handed ``batch`` at a time."""
    run = fish_summary.SwimSummary().start(summaries.Request("fish", {}), summaries.RunInfo(events, {}))
    for start in range(0, len(time), batch):
        run.add(time[start:start + batch], {name: values[start:start + batch] for name, values in arrays.items()})
    return run.entries()


def test_the_fish_metrics_period_follows_the_drivers_frequency():
    """A driver at 2 Hz gives windows of period 0.5 s: the plug-in reads the recorded omega."""
    time = np.linspace(0.0, 4.0, 401)
    arrays = {name: np.zeros_like(time) for name in fish_summary.RECORDED}
    arrays["x"] = 0.3 * time
    arrays["omega"] = np.full_like(time, 2 * math.tau)
    windows, notes = fish_entries(time, arrays)
    assert notes == [] and windows[0]["period"] == pytest.approx(0.5)
    assert windows[0]["mean_speed"] == pytest.approx(0.3, rel=1e-9)
    missing = fish_entries(time, {"omega": arrays["omega"]})
    assert missing == ([], [f"not recorded: {', '.join(fish_summary.RECORDED)}; swimming metrics skipped"])


def test_animation_seconds_sets_how_much_of_the_run_the_animation_shows(tmp_path, fmu_dir):
    require_fish()
    scenario = write_scenario(tmp_path, FISH_RECORDING_ONE_JOINT, {})
    out = tmp_path / "out"
    assert cli.main(["run", str(scenario), "--results", str(out), "--fmu-dir", str(fmu_dir),
                     "--animation-seconds", "0.5"]) == 0
    with Image.open(out / "swim.gif") as gif:
        assert gif.n_frames == 12  # the last floor(0.5 * 25) frames of the 2 s run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"]["fish"] and "swim.gif" in summary["files"]


@settings(max_examples=50)
@given(seconds=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6)))
def test_animation_seconds_takes_a_positive_number_of_seconds(seconds):
    text = str(seconds)
    try:
        expected = float(text)
    except ValueError:
        expected = None
    arguments = ["run", "s.yaml", f"--animation-seconds={text}"]
    if expected is not None and 0.0 < expected < math.inf:
        assert cli.make_parser().parse_args(arguments).animation_seconds == expected
        return
    error = io.StringIO()
    with pytest.raises(SystemExit) as exit_info, contextlib.redirect_stderr(error):
        cli.make_parser().parse_args(arguments)
    assert exit_info.value.code == 2
    assert "argument --animation-seconds: " in error.getvalue()
