"""The native FMUs in hosts with no Python inside.

tests/fmus/native_host/cosim_host.c, on libcosim's C API (libcosimc, shipped in the libcosimpy
wheel), runs two instances of each FMI 2.0 FMU; it must run with nothing but PATH and HOME in its
environment, agree exactly with the orchestrator (fmpy) on the same system, exit 0 every time,
and be clean under valgrind's memcheck. libcosim loads FMI 2.0 only, so
tests/fmus/native_host/fmi3_host.c, a plain C host on the FMI 3.0 headers, does the same for the FMI
3.0 builds against fmpy's FMI 3.0 host.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import textwrap
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmi_host import Instance3
from fmpy import extract, read_model_description
from orch_fixtures import write_scenario

from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration

HOST_SOURCE = Path(__file__).with_name("native_host") / "cosim_host.c"
FMI3_HOST_SOURCE = HOST_SOURCE.with_name("fmi3_host.c")
MEMCHECK = ("valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite", "--error-exitcode=99",
            "--track-origins=yes")
DEG = math.pi / 180.0  # as the host computes it, so that both start from the same doubles
STEPS = 200


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    """The compiled host, linked to the wheel's libcosimc with an rpath (no LD_LIBRARY_PATH)."""
    import libcosimpy

    if shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    library = Path(libcosimpy.__file__).parent / "libcosimc"
    binary = tmp_path_factory.mktemp("host") / "cosim_host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(binary), str(HOST_SOURCE),
                    f"-L{library}", "-lcosimc", f"-Wl,-rpath,{library}"], check=True)
    return binary


def run_host(host: Path, fmu_dir: Path, steps: int, wrapper: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    plain = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    fmus = (str(fmu_dir / f"{name}.fmu") for name in ("NACPG", "HopfCPG", "RoboticFish"))
    command = [*wrapper, str(host), str(steps), *fmus]
    return subprocess.run(command, capture_output=True, text=True, env=plain, timeout=600)


def table(csv: str) -> dict[str, np.ndarray]:
    lines = csv.strip().splitlines()
    names = lines[0].split(",")
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {name: values[:, i] for i, name in enumerate(names)}


def orchestrator_run(fmu_dir: Path, tmp_path: Path, steps: int) -> dict[str, np.ndarray]:
    """The host's system (see cosim_host.c), run by the orchestrator through fmpy."""
    gait = ", ".join(f"A_{k}: {a * DEG!r}" for k, a in enumerate((10, 15, 20, 25), start=1))
    lags = ", ".join(f"dphi_{k}: {lag * DEG!r}" for k, lag in enumerate((30, 15, 15), start=1))
    wires = "\n".join(f"  - {cpg}.theta_{k} -> {fish}.theta_cmd_{k}"
                       for cpg, fish in (("cpg", "fish"), ("hopf", "fish2")) for k in range(1, 5))
    text = textwrap.dedent(f"""\
        stop_time: {steps * 0.01!r}
        components:
          cpg: {{fmu: {fmu_dir}/NACPG.fmu, start: {{{gait}, {lags}}}}}
          fish: {{fmu: {fmu_dir}/RoboticFish.fmu}}
          hopf: {{fmu: {fmu_dir}/HopfCPG.fmu, start: {{{lags}, omega: {3.0 * math.pi!r}}}}}
          fish2: {{fmu: {fmu_dir}/RoboticFish.fmu}}
          cpg2: {{fmu: {fmu_dir}/NACPG.fmu, start: {{{gait}, h_a_2: 0.3, scheme: paper, topology: fully_connected,
                  start_from_rest: false}}}}
          hopf2: {{fmu: {fmu_dir}/HopfCPG.fmu, start: {{alpha: 5.0}}}}
        connections:
        """) + wires + "\n"
    system = resolve(load_scenario(write_scenario(tmp_path, text, {})))
    with Execution(system) as execution:
        execution.initialize()
        execution.run()
        return execution.recorder.arrays()


def test_a_host_without_python_matches_fmpy_exactly(host, fmu_dir, tmp_path):
    result = run_host(host, fmu_dir, STEPS)
    assert result.returncode == 0, result.stderr[-2000:]
    theirs = table(result.stdout)
    ours = orchestrator_run(fmu_dir, tmp_path, STEPS)
    columns = [name for name in theirs if name != "step"]
    assert len(columns) == 2 * (12 + 12 + 18)  # every output of two instances of each FMU
    worst = max(float(np.max(np.abs(ours[name][1:] - theirs[name]))) for name in columns)
    print(f"\nlibcosimc host vs orchestrator over {STEPS} steps, {len(columns)} outputs: {worst}")
    assert worst == 0.0
    assert theirs["fish.x"][-1] > 0.1 and np.ptp(theirs["cpg2.theta_2"]) > 0.1  # they did run


def test_the_host_exits_0_in_20_of_20_runs(host, fmu_dir):
    outputs = set()
    for _ in range(20):
        result = run_host(host, fmu_dir, 50)
        assert result.returncode == 0, result.stderr[-2000:]
        outputs.add(result.stdout)
    assert len(outputs) == 1


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_memcheck_finds_no_error_and_no_definite_leak(host, fmu_dir):
    result = run_host(host, fmu_dir, 100, MEMCHECK)
    summary = [line for line in result.stderr.splitlines() if "ERROR SUMMARY" in line or "definitely lost" in line]
    print("\n" + "\n".join(summary))
    assert result.returncode == 0, result.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr


@pytest.fixture(scope="session")
def fmi3_host(tmp_path_factory) -> Path:
    """The FMI 3.0 host, compiled against the FMI 3.0 headers fmpy ships."""
    if shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    binary = tmp_path_factory.mktemp("fmi3_host") / "fmi3_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{headers}", "-o", str(binary),
                    str(FMI3_HOST_SOURCE), "-ldl"], check=True)
    return binary


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("name, driven, value", [("NACPG", "A_2", 0.5), ("HopfCPG", "A_1", 0.3),
                                                 ("RoboticFish", "theta_cmd_1", 0.3),
                                                 ("HeadingController", "psi", 0.3)])
def test_fmi3_builds_in_a_c_host_match_fmpy_and_pass_memcheck(fmi3_host, fmu_dir, name, driven, value):
    fmu = fmu_dir / "fmi3" / f"{name}.fmu"
    description = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    folder = Path(extract(str(fmu)))
    library = folder / "binaries" / fmpy.platform_tuple / f"{name}.so"
    steps = 50
    plain = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    command = [*MEMCHECK, str(fmi3_host), str(library), description.guid, (folder / "resources").as_uri(),
               str(steps), str(refs[driven]), repr(value), *(str(refs[output]) for output in outputs)]
    result = subprocess.run(command, capture_output=True, text=True, env=plain, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr
    theirs = np.array([[float(v) for v in line.split(",")[1:]] for line in result.stdout.strip().splitlines()])
    first, second = Instance3(fmu), Instance3(fmu, {driven: value})
    ours = []
    for _ in range(steps):
        first.step()
        second.step()
        ours.append([*first.get(*outputs), *second.get(*outputs)])
    assert theirs.shape == (steps, 2 * len(outputs)) and np.array_equal(theirs, np.array(ours))
    assert not np.array_equal(theirs[:, :len(outputs)], theirs[:, len(outputs):])  # the input took effect
