"""The exit of a process that loaded pythonfmu FMUs: its status, its output and, under
``coverage run``, its coverage data survive skipping the interpreter's teardown."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration

EXITING = """
import atexit, sys
from nacpg_cosim.orchestration.fmi import FmuModel
from nacpg_cosim.orchestration.pythonfmu_exit import end_process, pythonfmu_loaded

atexit.register(print, "teardown ran")
if sys.argv[1] != "-":
    instance = FmuModel(sys.argv[1]).instantiate("cpg")
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    instance.do_step(0.0, 0.01)
print("pythonfmu loaded:", pythonfmu_loaded(), flush=False)  # flushed by end_process
end_process(3)
"""


@pytest.mark.parametrize("flavour, loaded", [("python", True), ("native", False), (None, False)])
def test_the_exit_keeps_status_output_and_coverage_and_skips_teardown_only_after_pythonfmu(
        fmu_dir, tmp_path, flavour, loaded):
    fmu = "-" if flavour is None else str((fmu_dir / "python" if flavour == "python" else fmu_dir) / "NACPG.fmu")
    data, script = tmp_path / "coverage.sqlite", tmp_path / "exiting.py"
    script.write_text(EXITING)
    result = subprocess.run([sys.executable, "-m", "coverage", "run", f"--data-file={data}",
                             "--source=nacpg_cosim.orchestration", str(script), fmu],
                            capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 3, result.stderr
    assert result.stdout.splitlines() == [f"pythonfmu loaded: {loaded}", *([] if loaded else ["teardown ran"])]
    with sqlite3.connect(data) as database:  # coverage's data file: the measured files and lines
        files = [path for (path,) in database.execute("select path from file")]
        lines = database.execute("select count(*) from line_bits").fetchone()[0]
    assert any(path.endswith("pythonfmu_exit.py") for path in files) and lines > 0
