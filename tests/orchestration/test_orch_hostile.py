"""`orchestrate` given what a hostile or careless user gives it: signals whatever SIGINT's
disposition, locks that are links, two sweeps into one folder, and input that must exit 2 with a
message, never a traceback or a hang."""

from __future__ import annotations

import csv
import os
import signal
import socket
import subprocess
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from orch_fixtures import SINE_GAIN, write_scenario

from nacpg_cosim.orchestration import cli

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
FISH = str(ROOT / "scenarios" / "fish-initial-gait.yaml")
ORCHESTRATE = str(Path(sys.executable).parent / "orchestrate")
SCENARIO = SINE_GAIN.replace(", g.integral]", "]")


def rows(path: Path) -> list[list[str]]:
    with path.open(newline="") as table:
        return list(csv.reader(table))


def test_sigterm_stops_a_background_sweep_with_143(fmu_dir, tmp_path):
    out = tmp_path / "sweep"
    command = [ORCHESTRATE, "sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), "--workers", "1",
               "--stop-time", "60", "--random", "5000", "--vary", "cpg.A_1=5..30 deg"]  # far longer than 12 s
    result = subprocess.run(["timeout", "--preserve-status", "-s", "TERM", "12", *command],
                            capture_output=True, text=True, timeout=120,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert result.returncode == 143, result.stderr
    assert "Traceback" not in result.stderr and "interrupted" in result.stderr
    table = rows(out / "sweep.csv")
    assert [int(row[0]) for row in table[1:]] == sorted({int(row[0]) for row in table[1:]})


@pytest.mark.parametrize("kind", ["symlink", "dangling symlink", "hard link", "fifo"])
def test_a_lock_file_that_is_a_link_or_not_a_file_is_refused_and_left_alone(tmp_path, fixture_fmus, capsys, kind):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    lock = out / ".orchestrate-run.lock"
    if kind == "fifo":
        os.mkfifo(lock)
    else:
        if kind != "dangling symlink":
            victim.write_text("the user's file\n")
        (os.link if kind == "hard link" else os.symlink)(victim, lock)
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 2
    err = capsys.readouterr().err
    what = {"symlink": "a symbolic link", "dangling symlink": "a symbolic link", "hard link": "a hard link to "
            "another file", "fifo": "not a regular file"}[kind]
    assert f"the results folder {out} cannot be written: its lock file .orchestrate-run.lock is {what}: " \
           "remove it" in err and "Traceback" not in err
    assert not (out / "timeseries.csv").exists()
    assert victim.read_text() == "the user's file\n" if kind != "dangling symlink" and kind != "fifo" \
        else not victim.exists()


def test_the_build_lock_is_never_followed(tmp_path, capsys):
    out, victim = tmp_path / "fmus", tmp_path / "victim.txt"
    out.mkdir()
    os.symlink(victim, out / ".build.lock")
    assert cli.main(["build", "--out", str(out)]) == 2
    assert f"cannot write {out}: its lock file .build.lock is a symbolic link: remove it" in capsys.readouterr().err
    assert not victim.exists() and list(out.iterdir()) == [out / ".build.lock"]


SMALL_SWEEP = ["--stop-time", "2", "--workers", "1", "--vary", "cpg.A_1=5..30 deg:4"]


def sweep(fmu_dir: Path, out: Path, *options: str) -> int:
    return cli.main(["sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), *options])


def test_a_sweep_into_a_folder_in_use_is_refused_naming_the_first(fmu_dir, tmp_path, capsys):
    from nacpg_cosim.orchestration.results import lock_folder

    out = tmp_path / "sweep"
    with lock_folder(out, "`orchestrate sweep first.yaml`", "--out"):
        assert sweep(fmu_dir, out, *SMALL_SWEEP) == 2
        err = capsys.readouterr().err
        assert f"the results folder {out} is in use by `orchestrate sweep first.yaml` (pid {os.getpid()}, " \
               "started " in err and "give another folder (--out)" in err
        assert not (out / "sweep.csv").exists()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0  # released on exit


def test_a_doubled_table_is_repaired_by_a_rerun(fmu_dir, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    whole, front = (out / "sweep.csv").read_text(), (out / "pareto.csv").read_text()
    header, *body = whole.splitlines(keepends=True)
    (out / "sweep.csv").write_text(header + "".join(body[::-1]) + "".join(body))  # two sweeps' rows, unsorted
    capsys.readouterr()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    assert "4 points (0 run now, 4 done before; 0 failed)" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == whole and (out / "pareto.csv").read_text() == front


@pytest.mark.parametrize("damage, problem", [
    ("7,0.1,completed,,2.0\n", "line 6: not a row of this sweep (5 of {cells} cells, index '7' of 0..3)"),
    ("x" * 30 + "\n", "line 6: not a row of this sweep (1 of {cells} cells, index 'xxxxxxxxxxxxxxxxxxxx' of 0..3)"),
    ('"unclosed\n', "line 6: not a row of this sweep"),
    ("\x00\n", "line 6: not a row of this sweep (1 of {cells} cells, index '\\x00' of"),
])
def test_a_damaged_table_exits_2_naming_the_line(fmu_dir, tmp_path, capsys, damage, problem):
    out = tmp_path / "sweep"
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    table = (out / "sweep.csv").read_text()
    before = table + damage
    (out / "sweep.csv").write_text(before)
    capsys.readouterr()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 2
    err = capsys.readouterr().err
    assert problem.format(cells=table.splitlines()[0].count(",") + 1) in err and "Traceback" not in err
    assert (out / "sweep.csv").read_text() == before


def problems_of(tmp_path, fixture_fmus, capsys, text: str, command: str = "run") -> str:
    """What ``command`` prints of ``text``, a scenario, after checking it exits 2 with no traceback
    and leaves no extracted FMU behind."""
    temporary = Path(os.environ["TMPDIR"]) if "TMPDIR" in os.environ else None
    before = set(temporary.iterdir()) if temporary else set()
    scenario = write_scenario(tmp_path, text, fixture_fmus)
    assert cli.main([command, str(scenario), *(["--results", str(tmp_path / "out")] if command == "run" else [])]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and not (tmp_path / "out" / "timeseries.csv").exists()
    assert temporary is None or set(temporary.iterdir()) == before
    return err


@pytest.mark.parametrize("command", ["validate", "run"])
def test_an_order_missing_a_component_exits_2(tmp_path, fixture_fmus, capsys, command):
    err = problems_of(tmp_path, fixture_fmus, capsys, SCENARIO + "order: [src]\n", command)
    assert "1 problem:" in err and "order ['src'] must name every component exactly once: ['src', 'g']" in err


@pytest.mark.parametrize("name, shown", [('"a\\0b"', r"'a\x00b'"), ('"."', "'.'"), ('" . "', "' . '"),
                                         ('"tab\\there"', r"'tab\there'"), ("../up", "'../up'")])
def test_a_name_that_is_no_folder_name_is_refused(tmp_path, fixture_fmus, capsys, name, shown):
    text = SCENARIO.replace("name: sine-gain", f"name: {name}")
    for command in ("validate", "run"):
        err = problems_of(tmp_path, fixture_fmus, capsys, text, command)
        assert ":1: 'name': must be a file name without '/', '\\' or '..', neither '.' nor with control " \
               f"characters (results/<name> is its default folder), got {shown}" in err
    assert not (Path("results") / "timeseries.csv").exists()


def test_complex_yaml_keys_are_each_reported(tmp_path, fixture_fmus, capsys):
    err = problems_of(tmp_path, fixture_fmus, capsys, SCENARIO + "? [a, b]\n: 1\n? {x: 1}\n: 2\n", "validate")
    assert "2 problems:" in err
    assert ":13: a key must be a name or a number, got a YAML sequence" in err
    assert ":15: a key must be a name or a number, got a YAML mapping" in err


@pytest.mark.parametrize("kind", ["/dev/zero", "fifo", "folder", "large"])
def test_a_scenario_that_is_no_regular_file_or_too_large_is_refused(tmp_path, capsys, kind):
    path = {"/dev/zero": Path("/dev/zero"), "fifo": tmp_path / "s.yaml", "folder": tmp_path,
            "large": tmp_path / "s.yaml"}[kind]
    if kind == "fifo":
        os.mkfifo(path)  # nobody writes it: opening it blocking would hang
    if kind == "large":
        path.write_text("# " + "x" * (16 * 2**20) + "\n")
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: cannot read the scenario: " + {
        "/dev/zero": "it is not a regular file (a scenario is a YAML file)",
        "fifo": "it is not a regular file (a scenario is a YAML file)", "folder": "Is a directory",
        "large": "it is larger than 16 MiB"}[kind] in err


def test_a_start_time_where_doubles_are_coarser_than_a_step_is_refused(tmp_path, fixture_fmus, capsys):
    text = SCENARIO.replace("stop_time: 1.0", "start_time: 1e15\nstop_time: 1000000000000001\nstep_size: 0.01")
    err = problems_of(tmp_path, fixture_fmus, capsys, text, "validate")
    assert "stop_time 1e+15 s: a double resolves 0.125 s there, too coarse for steps of 0.01 s (timestamps " \
           "would repeat); start nearer 0" in err
    fine = SCENARIO.replace("stop_time: 1.0", "start_time: 1e6\nstop_time: 1000001\nstep_size: 0.01")
    assert cli.main(["run", str(write_scenario(tmp_path, fine, fixture_fmus)), "--results", str(tmp_path / "out")]) == 0
    times = [float(row[0]) for row in rows(tmp_path / "out" / "timeseries.csv")[1:]]
    assert len(set(times)) == len(times) == 101 and times[-1] == 1000001


def defined_sweep(fmu_dir: Path, out: Path, *options: str):
    """The checked sweep of ``options`` on the fish scenario, without running it."""
    return cli._define_sweep(cli.make_parser().parse_args(
        ["sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), *options]))[0]


@pytest.mark.parametrize("constraint, kept", [("<= 20 deg", 5), ("< 20 deg", 4), (">= 20 deg", 1),
                                              ("<= 10 deg", 1), ("> 10 deg", 4)])
def test_a_constraint_at_a_grid_value_compares_it_as_equal(fmu_dir, tmp_path, constraint, kept):
    found = defined_sweep(fmu_dir, tmp_path / "s", "--vary", "cpg.A_2=10..20 deg:5",
                          "--constraint", f"cpg.A_2 {constraint}")
    assert len(found.points) == kept


@given(low=st.floats(-720, 720), span=st.floats(1e-3, 720), count=st.integers(2, 50))
def test_grid_ends_and_constraints_in_degrees_agree(low, span, count):
    from nacpg_cosim.orchestration.sweep.space import compare
    from nacpg_cosim.orchestration.units import Quantity

    high = low + span
    ends = [Quantity(value, "deg").to("rad") for value in (low, high)]
    grid = np.linspace(*ends, count)
    for value, end in ((low, grid[:1]), (high, grid[-1:])):
        for written in (value, float(f"{value:.15g}")):  # as the constraint reads it back
            bound = np.array([Quantity(written, "deg").to("rad")])
            assert compare("<=", end, bound)[0] and compare(">=", end, bound)[0]
            assert not compare("<", end, bound)[0] and not compare(">", end, bound)[0]


@pytest.mark.parametrize("options, problem", [
    (["--vary", "cpg.A_1=5..30 deg:10000", "--vary", "cpg.A_2=5..30 deg:10000"],
     "100,000,000 points (10,000 x 10,000); a sweep has at most 1,000,000 points: split it into several sweeps"),
    (["--vary", "cpg.A_1=5..30 deg:100000000000"],
     "--vary cpg.A_1=5..30 deg:100000000000: 100,000,000,000 values; a sweep has at most 1,000,000 points"),
    (["--random", "100000000", "--vary", "cpg.A_1=5..30 deg"],
     "100,000,000 points (--random); a sweep has at most 1,000,000 points"),
])
def test_a_sweep_too_large_is_refused_before_its_points_are_made(fmu_dir, tmp_path, capsys, options, problem):
    assert sweep(fmu_dir, tmp_path / "s", *options) == 2
    err = capsys.readouterr().err
    assert problem in err and "Traceback" not in err and not (tmp_path / "s").exists()


@pytest.mark.parametrize("argv, hint", [
    (["sweep", "s.yaml", "--vary", "cpg.omega=0.8,1,1.2", "Hz"], "quote it, --vary 'cpg.omega=0.8,1,1.2 Hz'"),
    (["sweep", "s.yaml", "--vary", "cpg.A_1=5..60", "deg:12"], "quote it, --vary 'cpg.A_1=5..60 deg:12'"),
    (["run", "s.yaml", "--set", "cpg.A_1=20", "deg"], "quote it, --set 'cpg.A_1=20 deg'"),
    (["run", "s.yaml", "stray"], None),
])
def test_a_unit_split_from_its_value_by_the_shell_says_to_quote_it(capsys, argv, hint):
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv)
    err = capsys.readouterr().err
    assert stopped.value.code == 2 and f"error: unrecognized arguments: {argv[-1]}" in err
    assert (hint in err) if hint else "quote it" not in err


def test_sweep_output_and_figures_give_units_and_say_what_the_pareto_list_leaves_out(
        fmu_dir, tmp_path, capsys, monkeypatch):
    from nacpg_cosim.orchestration import plots

    labels = {}
    for name in ("sweep_plot", "pareto_plot"):
        def capture(path, names, *rest, _name=name, _original=getattr(plots, name)):
            labels[_name] = (names, list(rest[1]) if _name == "sweep_plot" else None)
            return _original(path, names, *rest)
        monkeypatch.setattr(plots, name, capture)
    monkeypatch.setattr(cli, "PARETO_LINES", 1)
    out = tmp_path / "s"
    assert sweep(fmu_dir, out, "--stop-time", "3", "--workers", "1", "--vary", "cpg.A_1=5..30 deg:3",
                 "--vary", "cpg.omega=0.8,1.2 Hz") == 0
    printed = capsys.readouterr().out
    front = rows(out / "pareto.csv")[1:]
    assert len(front) > 1
    assert f"    ... and {len(front) - 1} more in {out / 'pareto.csv'}" in printed
    listed = next(line for line in printed.splitlines() if line.startswith(f"    #{front[0][0]} "))
    assert " rad, cpg.omega = " in listed and " rad/s: fish.mean_speed " in listed and listed.endswith(" m/s")
    assert labels["sweep_plot"] == (["cpg.A_1 [rad]", "cpg.omega [rad/s]"],
                                    ["fish.mean_speed [m/s]", "fish.lateral_velocity_swing [m/s]"])
    assert labels["pareto_plot"][0] == ("fish.mean_speed [m/s]", "fish.lateral_velocity_swing [m/s]")


@contextmanager
def peer(reply: bytes | None):
    """A TCP server on 127.0.0.1 that sends ``reply`` to whoever connects, or nothing (None:
    as an HTTP server waits for a request); yields its address."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []

    def serve():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            held.append(connection)
            if reply is not None:
                connection.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for connection in held:
            connection.close()


@pytest.mark.parametrize("reply, problem", [
    (None, "did not answer as a Dask scheduler within 0.5 s (a scheduler listens on 8786 by default, its "
           "dashboard on 8787)"),
    (b"HTTP/1.1 400 Bad Request\r\n\r\n", "does not answer as a Dask scheduler: it sent b'HTTP/1.1' first"),
    (b"\x00\x00", "does not answer as a Dask scheduler: it sent b'\\x00\\x00' first"),
])
def test_a_scheduler_that_does_not_answer_as_dask_exits_2_naming_it(fmu_dir, tmp_path, capsys, monkeypatch,
                                                                   reply, problem):
    from nacpg_cosim.orchestration import engine

    monkeypatch.setattr(engine, "SCHEDULER_DEADLINE", 0.5)
    with peer(reply) as address:
        assert sweep(fmu_dir, tmp_path / "s", *SMALL_SWEEP[:2], "--scheduler", address, *SMALL_SWEEP[4:]) == 2
    err = capsys.readouterr().err
    assert f"orchestrate sweep: --scheduler: {address} {problem}" in err and "Traceback" not in err


def test_a_scheduler_address_nobody_listens_on_exits_2(fmu_dir, tmp_path, capsys):
    with socket.create_server(("127.0.0.1", 0)) as taken:
        address = f"tcp://127.0.0.1:{taken.getsockname()[1]}"
    assert sweep(fmu_dir, tmp_path / "s", "--scheduler", address, "--vary", "cpg.A_1=5..30 deg:2") == 2
    assert f"cannot reach a Dask scheduler at {address}: Connection refused" in capsys.readouterr().err


LAUGHS = "[&a [1, 1, 1, 1, 1, 1, 1, 1, 1], " + ", ".join(
    f"&{b} [{', '.join([f'*{a}'] * 9)}]" for a, b in zip("abcdefg", "bcdefgh")) + "]"
"""A "billion laughs" list: 9^8 ones through aliases."""


@pytest.mark.parametrize("value, problem", [
    (LAUGHS, "as a list: YAML aliases reach more than 100 nodes again"),
    ("[" * 30_000 + "1" + "]" * 30_000, "as a list: the YAML is nested too deeply"),
    ("[" * 60_000 + "]" * 60_000, "a list of 120,000 characters; at most 100,000"),
    ("[1, [2, 3]]", "a ragged list"),
])
def test_a_set_list_with_aliases_or_deep_nesting_is_refused_at_once(tmp_path, fixture_fmus, capsys, value, problem):
    scenario = write_scenario(tmp_path, SCENARIO, fixture_fmus)
    assert cli.main(["validate", str(scenario), "--set", f"src.amplitude={value}"]) == 2
    err = capsys.readouterr().err
    assert problem in err and "Traceback" not in err
    assert len(err) < 2_000  # the value is not echoed whole


@pytest.fixture
def tiny_disk(tmp_path):
    """A 128 KiB tmpfs mounted for the test (root only: skipped elsewhere)."""
    folder = tmp_path / "disk"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=128k", "tmpfs", str(folder)],
                             capture_output=True).returncode == 0
    if not mounted:
        pytest.skip("cannot mount a tmpfs here (not root)")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_a_full_disk_is_one_message_and_whole_rows(tmp_path, fixture_fmus, capsys, tiny_disk):
    out = tiny_disk / "out"
    scenario = write_scenario(tmp_path, SCENARIO.replace("stop_time: 1.0", "stop_time: 100"), fixture_fmus)
    assert cli.main(["run", str(scenario), "--results", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"orchestrate run: writing the results in {out} failed: [Errno 28] No space left on device" in err
    assert "Traceback" not in err
    table = rows(out / "timeseries.csv")
    assert table[0] == ["time", "src.y", "g.y"] and len(table) < 10_002 and {len(row) for row in table} == {3}


def test_a_sweep_on_a_full_disk_is_one_message_and_a_rerun_completes_it(fmu_dir, tmp_path, capsys, tiny_disk):
    out, filler = tiny_disk / "sweep", tiny_disk / "filler"
    with filler.open("wb", buffering=0) as handle:  # the disk full but for 12 KiB: the table's first page or so
        with pytest.raises(OSError):
            while True:
                handle.write(b"\0" * 4096)
    os.truncate(filler, filler.stat().st_size - 12 * 1024)
    options = ["--stop-time", "1", "--workers", "1", "--vary", "cpg.A_1=5..30 deg:60"]
    assert sweep(fmu_dir, out, *options) == 1
    err = capsys.readouterr().err
    assert f"orchestrate sweep: writing the results in {out} failed: [Errno 28] No space left on device" in err
    assert "Traceback" not in err
    done = rows(out / "sweep.csv")
    assert {len(row) for row in done} == {len(done[0])} and len(done) < 61  # whole rows only
    filler.unlink()
    assert sweep(fmu_dir, out, *options) == 0
    assert [int(row[0]) for row in rows(out / "sweep.csv")[1:]] == list(range(60))


def test_the_examples_are_listed_with_whole_first_sentences(capsys):
    from nacpg_cosim import scenarios as examples

    assert cli.main(["example"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert len(listed) == len(examples.names()) >= 10
    for name, line in zip(examples.names(), listed):
        comment = " ".join(row.removeprefix("#").strip() for row in examples.example(name).read_text().splitlines()
                           if row.startswith("#"))
        sentence = examples.summary(name)
        assert line.split(None, 1) == [name, sentence]
        assert sentence.endswith(".") and comment.startswith(sentence) and len(sentence) > len("Fig. 7(b).")


@pytest.mark.parametrize("command", ["run", "sweep", "validate", "build", "example"])
def test_every_option_with_a_default_or_a_fallback_says_it(command):
    parser = cli.make_parser()
    subparsers = next(a for a in parser._actions if a.choices and command in a.choices)
    for action in subparsers.choices[command]._actions:
        takes_value = action.nargs != 0 and action.option_strings and action.dest != "help"
        if takes_value and (action.default is not None or action.dest in ("set", "scheduler", "stop_time")):
            assert "default" in action.help or "instead of" in action.help, (command, action.option_strings)


@pytest.mark.parametrize("entry", ["../escape.txt", "/abs.txt", "resources/../../up.txt", "..\\\\win.txt", "C:evil"])
def test_an_fmu_with_an_illegal_zip_path_exits_2_naming_the_entry(tmp_path, fixture_fmus, capsys, entry):
    import zipfile

    crafted = tmp_path / "fmus" / "Sine.fmu"
    crafted.parent.mkdir()
    with zipfile.ZipFile(fixture_fmus["OrchSine"]) as source, zipfile.ZipFile(crafted, "w") as target:
        for item in source.infolist():
            target.writestr(item, source.read(item))
        target.writestr(zipfile.ZipInfo(entry), "not the FMU's\n")
    err = problems_of(tmp_path, {**fixture_fmus, "OrchSine": crafted}, capsys, SCENARIO)
    assert f"{crafted}: illegal path in the archive: {entry!r} (absolute, or leaving the FMU's folder); the " \
           "FMU is refused, nothing is extracted" in err
    assert not any(path.name.endswith(".txt") for path in tmp_path.rglob("*"))


def test_an_fmu_warning_from_a_sweep_worker_names_its_point(fmu_dir, tmp_path):
    result = subprocess.run([ORCHESTRATE, "sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "s"),
                             "--workers", "1", "--stop-time", "2", "--vary", "cpg.A_4=40..80 deg:3"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    warned = [line for line in result.stderr.splitlines() if "exceeds the servo limits" in line]
    assert [line.split(":")[0] for line in warned] == ["point #1 (cpg.A_4 = 1.047)", "point #2 (cpg.A_4 = 1.396)"]
    assert all(": fish [logStatusWarning] theta_cmd = " in line for line in warned)


@given(body=st.text(max_size=400), points=st.integers(1, 50))
def test_any_table_text_reads_as_rows_or_named_problems(body, points):
    from nacpg_cosim.orchestration.sweep.table import read_rows

    header = ["index", "cpg.A_1", "status"]
    text = "index,cpg.A_1,status\n" + body
    problems, done = read_rows(Path("sweep.csv"), text[:text.rfind("\n") + 1], header, points)
    assert done <= set(range(points))
    assert all(p.message.startswith("sweep.csv") for p in problems)


@given(name=st.text(min_size=1, max_size=20))
def test_a_name_accepted_is_one_folder_inside_results(name):
    from nacpg_cosim.orchestration.scenario_file import _name

    try:
        accepted = _name(name)
    except ValueError as error:
        assert "must be a file name" in str(error)
        return
    folder = Path("results") / accepted
    assert folder.parent == Path("results") and folder.name == accepted and accepted.isprintable()
