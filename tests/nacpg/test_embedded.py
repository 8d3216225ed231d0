"""The NA-CPG firmware for a Cortex-M4F (nacpg_cosim.components.embedded) under QEMU's mps2-an386.

The firmware's theta_1..theta_4 per 10 ms tick must equal the native NACPG.fmu's through fmpy
for 10 s of the paper's initial gait and for the Fig. 8 sequence of parameter changes: bit for
bit but for newlib's libm, whose sin, cos, exp, atan2 and hypot differ from glibc's in the last
bit (the libm probe measures it per function), within RELATIVE of each value. The image must
link no heap, and the stack it used must fit the stack it reserves. Skipped when
arm-none-eabi-gcc or qemu-system-arm is missing (CI installs them).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmi_host import Instance
from hypothesis import given
from hypothesis import strategies as st
from test_nacpg_model import FIG8_END, FIG8_EVENTS, FIG8_START

from nacpg_cosim.components import embedded
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.scenarios import __file__ as scenarios_init

SCENARIO = Path(scenarios_init).parent / "paper-initial-gait.yaml"
THETA = ("theta_1", "theta_2", "theta_3", "theta_4")
JOINTS = range(1, 5)
NAMES = {"omega": lambda v: {"omega": v}, "amplitude": lambda v: {f"A_{k}": a for k, a in zip(JOINTS, v)},
         "offset": lambda v: {f"b_{k}": v for k in JOINTS}, "asymmetry": lambda v: {f"h_a_{k}": v for k in JOINTS},
         "lags": lambda v: {f"dphi_{k}": lag for k, lag in zip(JOINTS, v)}}
"""The Fig. 8 test's inputs as NACPG's variables."""

RELATIVE = 1e-12
"""The tolerance of the libm caveat, relative to each value (measured: 6.4e-15 at most)."""
EXACT = {"sqrt", "fmod", "remainder", "add", "multiply", "divide"}
"""Correctly rounded (sqrt and the arithmetic) or exact (fmod, remainder) by IEEE 754: libgcc's
software doubles and any libm give the host's bits."""

missing = embedded.toolchain_missing()
toolchain = pytest.mark.skipif(bool(missing), reason=f"not installed: {', '.join(missing)}")


@pytest.fixture(scope="module")
def description(fmu_dir):
    return embedded.nacpg_description(fmu_dir)


def fig8_schedule() -> embedded.Schedule:
    """FIG8_START, then each of FIG8_EVENTS before the step it names (step k is tick k - 1)."""
    start = {name: value for key, value in FIG8_START.items() for name, value in NAMES[key](value).items()}
    events = tuple(embedded.Setting(step - 1, name, float(value)) for step, change, _ in FIG8_EVENTS
                   for key, given_value in change.items() for name, value in NAMES[key](given_value).items())
    return embedded.Schedule(FIG8_END, tuple(start.items()), events)


def gait_schedule(description, seconds: float = 10.0) -> embedded.Schedule:
    """The CPG's start values and events of scenarios/paper-initial-gait.yaml, in SI, for ``seconds``."""
    scenario = load_scenario(SCENARIO)
    units = {v.get("name"): v.find("Real").get("unit") for v in description.find("ModelVariables")
             if v.find("Real") is not None}
    cpg = next(component for component in scenario.components if component.name == "cpg")
    start = tuple((s.target.variable, float(s.value.to(units[s.target.variable]))) for s in cpg.start)
    events = tuple(embedded.Setting(round(event.time / embedded.BASE_STEP), s.target.variable,
                                    float(s.value.to(units[s.target.variable])))
                   for event in scenario.events if event.time < seconds
                   for s in event.settings if s.target.component == "cpg")
    return embedded.Schedule(round(seconds / embedded.BASE_STEP), start, events)


def fmu_theta(fmu: Path, schedule: embedded.Schedule) -> np.ndarray:
    """theta after each 10 ms doStep of the native FMU, the schedule's events set before their steps."""
    instance = Instance(fmu, dict(schedule.start))
    events: dict[int, list[embedded.Setting]] = {}
    for event in schedule.events:
        events.setdefault(event.tick, []).append(event)
    theta = []
    for tick in range(schedule.ticks):
        for event in events.get(tick, []):
            instance.set(event.name, event.value)
        instance.step()
        theta.append(instance.get(*THETA))
    instance.close()
    return np.array(theta)


@pytest.fixture(scope="module")
def runs(description, fmu_dir, tmp_path_factory):
    """Each schedule: the firmware built for it, its run under QEMU and the FMU's theta."""
    out = {}
    for name, schedule in (("gait", gait_schedule(description)), ("fig8", fig8_schedule())):
        firmware = embedded.build_firmware(schedule, tmp_path_factory.mktemp(name), description)
        out[name] = firmware, embedded.run_firmware(firmware.elf, timeout=60), fmu_theta(fmu_dir / "NACPG.fmu",
                                                                                          schedule)
    return out


@toolchain
@pytest.mark.integration
@pytest.mark.parametrize("name", ["gait", "fig8"])
def test_firmware_gives_the_fmus_theta_but_for_libms_last_bit(runs, name):
    firmware, run, reference = runs[name]
    assert run.refusals == () and run.summary["late_settings"] == 0 and run.summary["lost_samples"] == 0
    assert run.theta.shape == reference.shape
    relative = np.abs(run.theta - reference) / np.abs(reference).clip(min=np.finfo(float).tiny)
    assert relative.max() <= RELATIVE, np.unravel_index(relative.argmax(), relative.shape)
    assert np.ptp(run.theta[-100:], axis=0).min() > 0.1  # it swims: no constant output compared
    same = (run.theta.view(np.uint64) == reference.view(np.uint64)).mean()
    print(f"{name}: {100 * same:.1f} % of {run.theta.size} values bit for bit, the largest difference "
          f"{relative.max():.2g} relative; {run.report()}\n{firmware.report()}")


@toolchain
@pytest.mark.integration
def test_newlibs_libm_differs_from_the_hosts_by_one_ulp_at_most_and_the_arithmetic_not(tmp_path):
    differences = embedded.libm_differences(tmp_path)
    assert {d.function for d in differences} == set(embedded.PROBED) | set(embedded.ARITHMETIC)
    for d in differences:
        print(f"{d.function}: {d.differing} of {d.arguments} results differ, by {d.max_ulps} ulp "
              f"({d.max_relative:.2g} relative) at most; {d.instructions_per_call:.0f} instructions a call")
        assert d.max_ulps <= (0 if d.function in EXACT else 1), d
        assert d.max_relative <= RELATIVE


@toolchain
@pytest.mark.integration
def test_firmware_links_no_heap_and_its_stack_fits(runs):
    for firmware, run, _ in runs.values():
        heap = set(embedded.HEAP_SYMBOLS) & embedded.linked_symbols(firmware.elf)
        assert not heap, f"{firmware.elf} links {sorted(heap)}"
        used, reserved = run.summary["stack_used"], run.summary["stack_reserved"]
        assert reserved == firmware.stack_reserved and 0 < used < reserved, (used, reserved)
        assert run.summary["model_bytes"] == firmware.model_bytes
        assert used < firmware.static_stack < reserved  # the bound leaves out only the libraries' frames:
        libraries = {name for name in firmware.uncounted if not name.startswith("__aeabi_")}  # libgcc's
        assert libraries <= set(embedded.PROBED) | {"memcpy", "memset", "strcmp"}, libraries


@toolchain
@pytest.mark.integration
def test_a_refused_start_value_stops_the_firmware_with_the_models_reason(description, tmp_path):
    # omega = 0 is within the declared [0, 50]: the model's own check (omega > 0) refuses it on the target
    firmware = embedded.build_firmware(embedded.Schedule(5, (("A_2", 0.1), ("omega", 0.0))), tmp_path, description)
    with pytest.raises(embedded.EmbeddedError, match=r"E 0 \d+ must be > 0 rad/s"):
        embedded.run_firmware(firmware.elf, timeout=30)


@given(ticks=st.integers(-3, 50), tick=st.integers(-5, 60),
       name=st.sampled_from(["omega", "A_3", "theta_1", "alpha", "scheme", "nope"]),
       value=st.one_of(st.floats(-10, 10), st.just(math.inf), st.just(math.nan)))
def test_schedule_problems_name_each_bad_setting(description, ticks, tick, name, value):
    problems = embedded.Schedule(ticks, events=(embedded.Setting(tick, name, value),)).problems(description)
    real = {v.get("name"): v.find("Real") for v in description.find("ModelVariables")}.get(name)
    low, high = (float(real.get(key, bound)) if real is not None else bound for key, bound in
                 (("min", -math.inf), ("max", math.inf)))
    expected = {"ticks": ticks < 1, "not in": not 0 <= tick < ticks, "no variable": name == "nope",
                "not a Real": name == "scheme", "cannot change": name in ("alpha", "theta_1"),
                "causality output": name == "theta_1", "not finite": not math.isfinite(value),
                "beyond its declared": real is not None and math.isfinite(value) and not low <= value <= high}
    found = {key: any(key in problem for problem in problems) for key in expected}
    assert found == expected, problems


@pytest.mark.integration
def test_the_command_line_names_each_bad_setting_and_exits_2(fmu_dir, tmp_path, capsys):
    status = embedded.main(["--out", str(tmp_path), "--fmu-dir", str(fmu_dir), "--seconds", "1",
                            "--at", "0.5:nope=1", "--at", "2:A_1=0.2", "--start", "theta_1=3"])
    error = capsys.readouterr().err
    assert status == 2 and "Traceback" not in error
    for problem in ("no variable 'nope'", "tick 200 (A_1): not in 0..99", "theta_1 cannot be set (causality output)"):
        assert problem in error
    assert not (tmp_path / "nacpg.elf").exists()


@pytest.fixture(scope="module")
def host_format(tmp_path_factory):
    """format.c's snprintf compiled for the host (as embedded_snprintf), through ctypes."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    library = tmp_path_factory.mktemp("format") / "format.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-Dsnprintf=embedded_snprintf", "-o", str(library),
                    str(embedded.FIRMWARE_DIR / "format.c")], check=True)
    function = ctypes.CDLL(str(library)).embedded_snprintf
    function.restype = ctypes.c_int

    def format_g(value: float, size: int = 64) -> tuple[str, int]:
        out = ctypes.create_string_buffer(size)
        needed = function(out, ctypes.c_size_t(size), b"must be %s %g%s", b">=", ctypes.c_double(value), b" rad")
        return out.value.decode(), needed
    return format_g


@pytest.mark.parametrize("bound", [0.0, 50.0, math.pi, -1.0, 1.0, 2 * math.pi, -2 * math.pi, math.inf, -math.inf])
def test_the_firmwares_snprintf_writes_the_range_messages_as_c_does(host_format, bound):
    assert host_format(bound) == ("must be >= %g rad" % bound, len("must be >= %g rad" % bound))


@given(st.floats(allow_nan=False, allow_infinity=False), st.integers(1, 40))
def test_the_firmwares_g_keeps_six_digits_and_truncates_like_snprintf(host_format, value, size):
    text, needed = host_format(value)
    assert text.startswith("must be >= ") and text.endswith(" rad")
    written = float(text.removeprefix("must be >= ").removesuffix(" rad"))
    assert abs(written - value) <= 5e-6 * abs(value) * (1 + 1e-9)  # 6 significant digits, rounded
    truncated, same = host_format(value, size)
    assert same == needed and truncated == text[:size - 1]
