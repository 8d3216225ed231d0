"""The native FMUs on every platform: x86_64 Linux, x86_64 Windows and aarch64 Linux.

Every native FMU (FMI 2.0 and 3.0) carries exactly the platforms built, each binary of the right
format; a Windows DLL exports the FMI functions and imports nothing but KERNEL32 and msvcrt.
tests/fmus/native_host/system_host.c, cross-compiled for each platform, runs a scenario's FMUs,
wires and events with two copies of the system, under wine64 for Windows and qemu-aarch64 for ARM:
the paper's (NACPG -> RoboticFish) and the heading controller's closed loops, heading-step and
waypoints (HeadingController -> NACPG -> RoboticFish -> HeadingController). On x86_64 Linux it gives
the orchestrator's numbers bit for bit. Elsewhere its outputs equal x86_64 Linux's bit for bit, or,
where the platform's libm rounds a function differently (tests/fmus/native_host/libm_probe.c says
which), within :data:`LIBM_TOLERANCE`. A test skips when the platform's compiler or runner is missing.
"""
from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import shutil
import struct
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from nacpg_cosim.components import native_build
from nacpg_cosim.components.build import COMPONENTS, BuiltinLocator, build_all, is_current
from nacpg_cosim.orchestration import cli
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.scenarios import __path__ as scenario_folders

pytestmark = pytest.mark.integration

HOSTS = Path(__file__).with_name("native_host")
SCENARIO_FOLDER = Path(scenario_folders[0])
PLATFORM_STEPS = {"paper-initial-gait": 1000, "heading-step": 1200, "waypoints": 1100}
"""The scenarios run on every platform, each for this many 10 ms steps: the paper's for 10 s,
heading-step 2 s past its step to 90 deg at 10 s, waypoints 0.8 s past reaching its first
waypoint at 10.2 s."""
NATIVE_NAMES = ("NACPG", "RoboticFish", "HeadingController")
"""The native FMUs those scenarios use."""
LIBM_TOLERANCE = 1e-12
"""Relative, of each output's largest magnitude over the run: where a platform's libm rounds sin,
cos, exp, ... differently in the last bit (relative 2.2e-16 to 5.6e-16, libm_probe.c)."""
PROBE_COUNT = 20000
WINE = Path("/usr/lib/wine/wine64")
RUNNERS = {"x86_64-linux": (), "x86_64-windows": (str(WINE),),
           "aarch64-linux": ("qemu-aarch64", "-L", "/usr/aarch64-linux-gnu")}
"""How this x86_64 Linux machine runs a program of each platform."""
NATIVE_KEYS = [key for key, component in COMPONENTS.items() if component.native_sources]
ELF_MACHINES = {"x86_64-linux": 0x3E, "aarch64-linux": 0xB7}
MATH = {"sin", "cos", "exp", "log", "atan2", "hypot", "_hypot", "fmod", "remainder", "floor", "sqrt", "pow"}
"""The libm functions the models call (and hypot's msvcrt name)."""


def binary_format(data: bytes) -> str:
    """The platform a shared library's header says it is for ("x86_64-linux", "aarch64-linux",
    "x86_64-windows"), from the ELF or PE header bytes; "unknown" otherwise."""
    if data[:4] == b"\x7fELF" and data[4] == 2:  # 64-bit ELF
        machine = struct.unpack_from("<H", data, 18)[0]
        return next((name for name, code in ELF_MACHINES.items() if code == machine), "unknown")
    if data[:2] == b"MZ":
        header = struct.unpack_from("<I", data, 0x3C)[0]
        machine = struct.unpack_from("<H", data, header + 4)[0]
        magic = struct.unpack_from("<H", data, header + 24)[0]  # the optional header's: PE32+
        if data[header:header + 4] == b"PE\0\0" and machine == 0x8664 and magic == 0x20B:
            return "x86_64-windows"
    return "unknown"


def test_every_native_fmu_lists_exactly_the_platforms_built_in_their_formats(fmu_dir):
    built, _ = native_build.available_platforms()
    for key in NATIVE_KEYS:
        component = COMPONENTS[key]
        with zipfile.ZipFile(fmu_dir / f"{key}.fmu") as archive:
            binaries = sorted(name for name in archive.namelist() if name.startswith("binaries/"))
            expected = sorted(f"binaries/{native_build.PLATFORMS[name].folder(component.fmi_version)}/"
                              f"{component.name}{native_build.PLATFORMS[name].suffix}" for name in built)
            assert binaries == expected, key
            for name in built:
                platform = native_build.PLATFORMS[name]
                entry = f"binaries/{platform.folder(component.fmi_version)}/{component.name}{platform.suffix}"
                assert binary_format(archive.read(entry)) == name, (key, entry)


def test_the_folders_follow_the_standard_and_fmpy():
    """FMI 2.0 names no ARM platform: aarch64 takes FMI 3.0's tuple there too (Reference FMUs, fmpy)."""
    platforms = native_build.PLATFORMS
    assert [platforms[name].folder("2.0") for name in platforms] == ["linux64", "win64", "aarch64-linux"]
    assert [platforms[name].folder("3.0") for name in platforms] == list(platforms)


def test_a_machine_of_no_listed_platform_builds_its_own_binary(monkeypatch):
    """macOS, say: its cc builds the one binary, in fmpy's folders, beside no cross-compiled one."""
    monkeypatch.setattr(native_build, "host_platform", lambda: "aarch64-darwin")
    assert (native_build.platform_folder("2.0"), native_build.platform_folder("3.0")) == ("darwin64", "aarch64-darwin")
    assert native_build.shared_library_suffix() == ".dylib"
    assert list(native_build.known_platforms()) == [*native_build.PLATFORMS, "aarch64-darwin"]
    assert native_build.known_platforms()["x86_64-linux"].compiler() == shutil.which("x86_64-linux-gnu-gcc")


def test_the_windows_dlls_export_fmi_and_import_only_the_system(fmu_dir, tmp_path):
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if objdump is None or "x86_64-windows" not in native_build.available_platforms()[0]:
        pytest.skip("no mingw-w64 toolchain")
    for key in NATIVE_KEYS:
        prefix = "fmi2" if COMPONENTS[key].fmi_version == "2.0" else "fmi3"
        folder = native_build.PLATFORMS["x86_64-windows"].folder(COMPONENTS[key].fmi_version)
        name = COMPONENTS[key].name
        with zipfile.ZipFile(fmu_dir / f"{key}.fmu") as archive:
            dll = tmp_path / f"{name}.dll"
            dll.write_bytes(archive.read(f"binaries/{folder}/{name}.dll"))
        headers = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
        imported = {line.split(":")[1].strip() for line in headers.splitlines() if "DLL Name:" in line}
        assert imported == {"KERNEL32.dll", "msvcrt.dll"}, key
        # mingw-w64's own libm is linked in, but for hypot: Windows computes what Wine does but for it
        functions = set(headers[headers.index("DLL Name: msvcrt.dll"):].split())
        assert functions & MATH <= {"_hypot"}, (key, functions & MATH)
        for function in ("DoStep", "Instantiate" if prefix == "fmi2" else "InstantiateCoSimulation", "GetVersion"):
            assert f" {prefix}{function}\n" in headers, (key, function)


def without_compiler(monkeypatch, name: str) -> None:
    """Make ``name``'s cross-compiler a program this machine lacks."""
    missing = dataclasses.replace(native_build.PLATFORMS[name], cross_compiler="no-such-cross-gcc")
    monkeypatch.setitem(native_build.PLATFORMS, name, missing)


def test_build_skips_platforms_without_a_compiler_and_says_why(fmu_dir, tmp_path, monkeypatch, capsys):
    without_compiler(monkeypatch, "aarch64-linux")
    shutil.copytree(fmu_dir / "python", tmp_path / "python")  # the twins: only the native FMU is built
    assert cli.main(["build", "--out", str(tmp_path), "NACPG"]) == 0
    err = capsys.readouterr().err
    assert "orchestrate build: skipping platform aarch64-linux: compiler not found (no-such-cross-gcc)" in err
    assert native_build.binary_platforms(tmp_path / "NACPG.fmu", "2.0") == set(native_build.available_platforms()[0])
    assert "aarch64-linux" not in native_build.binary_platforms(tmp_path / "NACPG.fmu", "2.0")


def test_build_refuses_platforms_it_cannot_build_naming_every_problem(tmp_path, monkeypatch, capsys):
    without_compiler(monkeypatch, "aarch64-linux")
    status = cli.main(["build", "--out", str(tmp_path), "--platforms", "aarch64-linux,sparc-solaris", "NoSuch"])
    err = capsys.readouterr().err
    assert status == 2
    assert "unknown component(s) NoSuch" in err
    assert "unknown platform(s) sparc-solaris; known: x86_64-linux, x86_64-windows, aarch64-linux" in err
    assert "cannot build for aarch64-linux: compiler not found (no-such-cross-gcc)" in err
    assert not any(tmp_path.iterdir())


@given(st.lists(st.sampled_from([*native_build.PLATFORMS, "x86_64-darwin", "win64", "", " ", "arm"]), min_size=1,
                max_size=5))
@settings(max_examples=60)
def test_platforms_with_an_unknown_name_are_refused_naming_each(names):
    """Any --platforms text that names an unknown platform (or none) builds nothing and says which."""
    unknown = [name.strip() for name in names if name.strip() and name.strip() not in native_build.PLATFORMS]
    assume(unknown or not any(name.strip() for name in names))
    with tempfile.TemporaryDirectory() as out, contextlib.redirect_stderr(io.StringIO()) as err:
        assert cli.main(["build", "--out", out, "--platforms", ",".join(names)]) == 2
        assert not any(Path(out).iterdir())
    message, known = err.getvalue(), "known: x86_64-linux, x86_64-windows, aarch64-linux"
    if unknown:
        assert f"unknown platform(s) {', '.join(unknown)}; {known}" in message
    else:
        assert f"--platforms names no platform; {known}" in message


def test_platforms_builds_those_only_and_the_cache_never_serves_fewer(fmu_dir, tmp_path, capsys):
    host = native_build.host_platform()
    shutil.copytree(fmu_dir / "python", tmp_path / "python")
    assert cli.main(["build", "--out", str(tmp_path), "--platforms", host, "fmi3/HopfCPG"]) == 0
    assert capsys.readouterr().err == ""  # nothing skipped: the platforms were named
    fmu, component = tmp_path / "fmi3" / "HopfCPG.fmu", COMPONENTS["fmi3/HopfCPG"]
    assert native_build.binary_platforms(fmu, "3.0") == {host}
    assert is_current(component, fmu)  # enough to run here
    others = tuple(name for name in native_build.available_platforms()[0] if name != host)
    if not others:
        pytest.skip("no cross-compiler installed")
    assert not is_current(component, fmu, (host, *others))
    build_all(tmp_path, ["fmi3/HopfCPG"], (host, *others))
    assert native_build.binary_platforms(fmu, "3.0") == {host, *others}
    assert not is_current(component, fmu, (host,))  # an FMU holds exactly the platforms asked for


# --- the same numbers on every platform --------------------------------------------------------

def require(platform: str) -> None:
    """Skip unless this machine can compile for ``platform`` and run its programs."""
    if platform not in native_build.available_platforms()[0]:
        pytest.skip(f"no compiler for {platform}")
    runner = RUNNERS[platform]
    if runner and shutil.which(runner[0]) is None:
        pytest.skip(f"{runner[0]} is not installed")


def wine_environment(prefix: Path) -> dict[str, str]:
    return {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all",
            "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no .NET or browser to install in a new prefix


@pytest.fixture(scope="session")
def wine_prefix(tmp_path_factory):
    """One Wine prefix for the session (made by wineboot: about 12 s), its wineserver kept running
    until the end (a program then starts in 0.3 s, not 1.6 s)."""
    prefix = tmp_path_factory.mktemp("wine")
    server = WINE.with_name("wineserver")
    if not (WINE.exists() and server.exists()):
        yield prefix  # require() skips the Windows tests
        return
    subprocess.run([str(WINE), "wineboot", "-i"], env=wine_environment(prefix), capture_output=True, timeout=300,
                   check=True)
    subprocess.run([str(server), "-p"], env=wine_environment(prefix), check=True)
    yield prefix
    subprocess.run([str(server), "-k"], env=wine_environment(prefix))


def run_on(platform: str, program: Path, arguments: list[str], wine_prefix: Path) -> str:
    """Run ``program`` (compiled for ``platform``) in its folder and return its output."""
    # into files, not pipes: Wine's service processes, which outlive the program, inherit them
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        result = subprocess.run([*RUNNERS[platform], f"./{program.name}", *arguments], cwd=program.parent,
                                stdout=out, stderr=err, env=wine_environment(wine_prefix), timeout=120)
        out.seek(0), err.seek(0)
        assert result.returncode == 0, err.read()
        return out.read()


def compile_program(platform: str, source: Path, folder: Path) -> Path:
    """``source`` compiled for ``platform`` into ``folder``, with the project's flags."""
    folder.mkdir(parents=True, exist_ok=True)
    chosen = native_build.PLATFORMS[platform]
    program = folder / (source.stem + (".exe" if chosen.suffix == ".dll" else ""))
    libraries = ["-lm"] if chosen.suffix == ".dll" else ["-lm", "-ldl"]
    subprocess.run([chosen.compiler(), *native_build.PORTABLE_FLAGS, "-Wall", "-Wextra", "-Werror",
                    *(flag for flag in chosen.link_flags if flag != "-fPIC"), f"-I{native_build.fmi_include_dir()}",
                    "-o", str(program), str(source), *libraries], check=True)
    return program


def bits(text: str) -> np.ndarray:
    """The host's or probe's lines of 16-hex-digit bit patterns as doubles, row by row."""
    rows = [[int(item, 16) for item in line.split(",")[1:]] for line in text.strip().splitlines()]
    return np.array(rows, dtype=np.uint64).view(np.float64)


def host_call(fmu_dir: Path, scenario_name: str, fmi_version: str, suffix: str) -> tuple[list[str], list[str]]:
    """system_host's arguments for the scenario ``scenario_name`` in FMI ``fmi_version``, the FMUs'
    libraries (file names ending in ``suffix``) beside the host, and the names of the columns of
    one copy it prints: every output of each FMU."""
    scenario = load_scenario(SCENARIO_FOLDER / f"{scenario_name}.yaml")
    numbers = {part.name: number for number, part in enumerate(scenario.components)}
    descriptions = {part.name: read_model_description(str(fmu_dir / f"{fmu_key(part.fmu, fmi_version)}.fmu"))
                    for part in scenario.components}
    variables = {name: {v.name: v for v in description.modelVariables} for name, description in descriptions.items()}

    def reference(ref) -> str:
        return f"{numbers[ref.component]}.{variables[ref.component][ref.variable].valueReference}"

    def value_bits(setting) -> str:
        value = setting.value.to(variables[setting.target.component][setting.target.variable].unit)
        return f"{struct.unpack('<Q', struct.pack('<d', value))[0]:016x}"

    def listed(items: list[str]) -> str:
        return ",".join(items) or "-"

    wires = listed([f"{reference(c.source)}:{reference(c.target)}" for c in scenario.connections])
    events = listed([f"{round(event.time / scenario.step_size)}:{reference(s.target)}:{value_bits(s)}"
                     for event in scenario.events for s in event.settings])
    arguments, columns = [fmi_version[0], str(PLATFORM_STEPS[scenario_name]), wires, events], []
    for part in scenario.components:
        description = descriptions[part.name]
        outputs = [v for v in description.modelVariables if v.causality == "output"]
        starts = listed([f"{variables[part.name][s.target.variable].valueReference}:{value_bits(s)}"
                         for s in part.start])
        # a path for dlopen, a bare name for LoadLibrary, which looks beside the program
        library = ("" if suffix == ".dll" else "./") + part.fmu + suffix
        arguments += [library, description.guid, starts, listed([str(v.valueReference) for v in outputs])]
        columns += [f"{part.name}.{v.name}" for v in outputs]
    return arguments, columns


def fmu_key(name: str, fmi_version: str) -> str:
    """The built-in component name of the native ``name`` in FMI ``fmi_version``."""
    return name if fmi_version == "2.0" else f"fmi3/{name}"


@pytest.fixture(scope="session")
def platform_runs(fmu_dir, tmp_path_factory, wine_prefix):
    """system_host's output on a platform for a scenario and an FMI version, run once per session."""
    runs: dict[tuple[str, str, str], np.ndarray] = {}
    hosts: dict[tuple[str, str], Path] = {}

    def run(platform: str, scenario_name: str, fmi_version: str) -> np.ndarray:
        if (platform, scenario_name, fmi_version) not in runs:
            require(platform)
            chosen = native_build.PLATFORMS[platform]
            if (platform, fmi_version) not in hosts:
                folder = tmp_path_factory.mktemp(f"{platform}-fmi{fmi_version[0]}")
                for name in NATIVE_NAMES:
                    with zipfile.ZipFile(fmu_dir / f"{fmu_key(name, fmi_version)}.fmu") as archive:
                        library = f"{name}{chosen.suffix}"
                        (folder / library).write_bytes(archive.read(f"binaries/{chosen.folder(fmi_version)}/{library}"))
                hosts[platform, fmi_version] = compile_program(platform, HOSTS / "system_host.c", folder)
            arguments, _ = host_call(fmu_dir, scenario_name, fmi_version, chosen.suffix)
            runs[platform, scenario_name, fmi_version] = bits(run_on(platform, hosts[platform, fmi_version], arguments,
                                                                     wine_prefix))
        return runs[platform, scenario_name, fmi_version]

    return run


@pytest.fixture(scope="session")
def libm_differences(fmu_dir, tmp_path_factory, wine_prefix):
    """Per platform and function, the largest relative difference of its libm from x86_64 Linux's."""
    measured: dict[str, dict[str, float]] = {}

    def differences(platform: str) -> dict[str, float]:
        if platform not in measured:
            outputs = {}
            for name in ("x86_64-linux", platform):
                require(name)
                folder = tmp_path_factory.mktemp(f"probe-{name}")
                probe = compile_program(name, HOSTS / "libm_probe.c", folder)
                text = run_on(name, probe, [str(PROBE_COUNT)], wine_prefix)
                outputs[name] = ([line.split(",")[0] for line in text.strip().splitlines()], bits(text))
            names, reference = outputs["x86_64-linux"]
            values = outputs[platform][1]
            relative = np.abs(values - reference) / np.maximum(np.abs(reference), np.finfo(float).tiny)
            measured[platform] = {name: float(row.max()) for name, row in zip(names, relative)}
        return measured[platform]

    return differences


@pytest.mark.parametrize("platform", ["x86_64-windows", "aarch64-linux"])
def test_each_platforms_libm_is_within_the_last_bits(platform, libm_differences):
    differences = libm_differences(platform)
    print(platform, {name: f"{value:.2g}" for name, value in differences.items()})
    assert set(differences) == {"sin", "cos", "exp", "log", "atan2", "hypot", "fmod", "remainder", "sqrt"}
    for name in ("fmod", "remainder", "sqrt"):  # exact in IEEE 754: every libm agrees
        assert differences[name] == 0.0, name
    assert max(differences.values()) < 4 * np.finfo(float).eps


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
@pytest.mark.parametrize("scenario_name", list(PLATFORM_STEPS))
def test_the_host_runs_each_scenario_as_the_orchestrator_does(scenario_name, fmi_version, fmu_dir, platform_runs):
    """On x86_64 Linux system_host gives `orchestrate run`'s numbers bit for bit: it starts, wires,
    steps and sets at events what the scenario says, so the other platforms are held to the scenario."""
    scenario = load_scenario(SCENARIO_FOLDER / f"{scenario_name}.yaml")
    parts = tuple(dataclasses.replace(part, fmu=fmu_key(part.fmu, fmi_version)) for part in scenario.components)
    scenario = dataclasses.replace(scenario, components=parts)
    with Execution.from_scenario(scenario, BuiltinLocator(fmu_dir)) as execution:
        execution.step(PLATFORM_STEPS[scenario_name])
        recorded = execution.recorder.arrays()
    _, columns = host_call(fmu_dir, scenario_name, fmi_version, ".so")
    host = platform_runs("x86_64-linux", scenario_name, fmi_version)
    recorded.pop("time")
    for name, values in recorded.items():
        assert np.array_equal(host[:, columns.index(name)].view(np.uint64), values.view(np.uint64)), name
    if "controller.heading_cmd" in recorded:  # the run goes past the heading step, or the first waypoint
        assert abs(recorded["controller.heading_cmd"][-1] - recorded["controller.heading_cmd"][1]) > 1.0


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
@pytest.mark.parametrize("platform", ["x86_64-windows", "aarch64-linux"])
@pytest.mark.parametrize("scenario_name", list(PLATFORM_STEPS))
def test_each_scenario_gives_linux64s_numbers_on_every_platform(scenario_name, platform, fmi_version, platform_runs,
                                                                libm_differences):
    reference = platform_runs("x86_64-linux", scenario_name, fmi_version)
    run = platform_runs(platform, scenario_name, fmi_version)
    assert run.shape == reference.shape == (PLATFORM_STEPS[scenario_name] + 1, reference.shape[1])
    half = reference.shape[1] // 2
    assert np.array_equal(run[:, :half].view(np.uint64), run[:, half:].view(np.uint64))  # the two copies agree
    if not np.array_equal(run.view(np.uint64), reference.view(np.uint64)):
        differing = [name for name, value in libm_differences(platform).items() if value > 0]
        assert differing, f"{platform} differs from x86_64-linux with the same libm"
        scale = np.max(np.abs(reference), axis=0)
        relative = np.max(np.abs(run - reference), axis=0) / np.where(scale > 0, scale, 1.0)
        print(scenario_name, platform, fmi_version, f"largest relative difference {relative.max():.3g} "
              f"(libm: {differing})")
        assert relative.max() <= LIBM_TOLERANCE
