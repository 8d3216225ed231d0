"""Build and run the NA-CPG firmware for a Cortex-M4F (``components/nacpg_fmu/embedded/``).

The firmware is NACPG.fmu's C model (``nacpg_fmu/native/nacpg.c`` and ``cpg_common.c``, the same
files, behind ``fmu_native/model.h``) without FMI, stepped from a 10 ms SysTick interrupt, with
its own startup code, vector table and linker script for QEMU's ``mps2-an386`` board and
semihosting for output and exit. :func:`build_firmware` compiles it with ``arm-none-eabi-gcc``:
the model's ``variables.h`` and ``variables.c`` come from NACPG's model description as in the FMU build
(:func:`~nacpg_cosim.components.native_build.variable_sources`), and the settings to apply (a
:class:`Schedule`, SI units) become ``schedule.h``. :func:`run_firmware` runs it under
``qemu-system-arm`` and reads theta_1..theta_4 of every tick back bit for bit.

    python -m nacpg_cosim.components.embedded --seconds 10 --start omega=3.14 --at 5:A_4=0.5 --run

The model computes in double precision, which the Cortex-M4F's FPU (single precision) lacks:
every double operation is a libgcc routine (``__aeabi_dadd``, ``__aeabi_dmul``, ...), and libm's
functions are newlib's, in software too.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import math
import operator
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from nacpg_cosim.components import build, native_build

FIRMWARE_DIR = build.COMPONENTS_DIR / "nacpg_fmu" / "embedded"
MODEL_DIR = build.COMPONENTS_DIR / "nacpg_fmu" / "native"
MODEL_SOURCES = (MODEL_DIR / "nacpg.c", MODEL_DIR / "cpg_common.c")
"""NACPG.fmu's C model: the files the FMU compiles, not copies."""
FIRMWARE_SOURCES = tuple(FIRMWARE_DIR / name for name in ("firmware.c", "startup.c", "semihosting.c", "format.c"))
LINKER_SCRIPT = FIRMWARE_DIR / "mps2_an386.ld"
INCLUDE_DIRS = (FIRMWARE_DIR, MODEL_DIR, native_build.NATIVE_DIR)
COMPILER = "arm-none-eabi-gcc"
QEMU = "qemu-system-arm"
TARGET_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
"""The Cortex-M4F (STM32F4-class): Thumb-2, the single-precision FPU, floats passed in its registers."""
_HOST_ONLY = {"-fPIC", "-shared", "-fvisibility=hidden"}
CFLAGS = (*TARGET_FLAGS, *(flag for flag in native_build.CFLAGS if flag not in _HOST_ONLY),
          "-ffunction-sections", "-fdata-sections", "-fstack-usage", "-fcallgraph-info=su")
"""The native FMUs' flags where they apply (no fused multiply-add, no fast-math), for the target."""
LDFLAGS = ("-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections", f"-T{LINKER_SCRIPT}")
"""startup.c's reset and vectors, newlib-nano's libc and libm, no system calls: a missing one
(``_sbrk``, ``_write``) fails the link."""
CORE_CLOCK = 25_000_000
"""mps2-an386's core clock [Hz], which SysTick counts."""
BASE_STEP = 0.01
"""One tick: one model_step, MODEL_BASE_STEP [s]."""
SYSTICK_RELOAD = round(CORE_CLOCK * BASE_STEP) - 1
DEFAULT_STACK = 4096
"""Bytes of stack the linker script reserves (main and the interrupt share it)."""
EXCEPTION_FRAME = 108
"""Bytes the core pushes when an interrupt preempts code that used the FPU: 26 words (r0-r3,
r12, lr, pc, xPSR, s0-s15, FPSCR, a reserved word) and one for 8-byte alignment."""
INDIRECT_CALLEES = ("real_slot",)
"""What the model calls through a pointer: cpg_store's ``find``, which nacpg.c passes as real_slot."""
HEAP_SYMBOLS = ("malloc", "_malloc_r", "free", "_free_r", "realloc", "_realloc_r", "calloc", "_sbrk", "_sbrk_r")
ICOUNT_SHIFT = 0
"""QEMU runs with ``-icount shift=0,sleep=off``: 1 instruction is 1 ns of emulated time, and a
sleeping core (WFI) jumps to the next timer event, so 10 s of ticks take well under 10 s."""
INSTRUCTIONS_PER_COUNT = 1e9 / CORE_CLOCK / 2**ICOUNT_SHIFT
"""Instructions executed per SysTick count under that -icount."""


class EmbeddedError(RuntimeError):
    """The firmware cannot be built or run: its schedule, the toolchain, QEMU or the run failed."""


@dataclass(frozen=True)
class Setting:
    """Set ``name`` (a Real variable of NACPG) to ``value`` (its SI unit) before the step from
    ``tick`` x 10 ms; tick 0 is the first step."""

    tick: int
    name: str
    value: float


@dataclass(frozen=True)
class Schedule:
    """What the firmware does: start values before initialization, then ``ticks`` steps with
    the ``events`` applied by the interrupt at the start of their ticks."""

    ticks: int
    start: tuple[tuple[str, float], ...] = ()
    events: tuple[Setting, ...] = ()

    def problems(self, description: ElementTree.Element) -> list[str]:
        """Every reason NACPG's model ``description`` (FMI 2.0) refuses this schedule."""
        variables = {v.get("name"): v for v in description.find("ModelVariables")}
        problems = [] if self.ticks >= 1 else [f"ticks = {self.ticks!r}: give at least 1"]
        for when, name, value, running in (*(("start", n, v, False) for n, v in self.start),
                                           *((f"tick {e.tick}", e.name, e.value, True) for e in self.events)):
            variable = variables.get(name)
            if variable is None:
                problems.append(f"{when}: NACPG has no variable {name!r}")
            elif variable.find("Real") is None:
                problems.append(f"{when}: {name} is not a Real variable (the firmware sets Reals only)")
            elif running and variable.get("causality") != "input" and variable.get("variability") != "tunable":
                problems.append(f"{when}: {name} cannot change while running (causality "
                                f"{variable.get('causality')}, variability {variable.get('variability')}); "
                                "set it in start")
            elif not running and variable.get("causality") not in ("input", "parameter"):
                problems.append(f"{when}: {name} cannot be set (causality {variable.get('causality')}); "
                                "only inputs and parameters can")
            if not math.isfinite(value):
                problems.append(f"{when}: {name} = {value!r} is not finite")
            elif variable is not None and variable.find("Real") is not None:  # what the FMU's wrapper checks
                real = variable.find("Real")
                for bound, outside in (("min", value.__lt__), ("max", value.__gt__)):
                    if real.get(bound) is not None and outside(float(real.get(bound))):
                        problems.append(f"{when}: {name} = {value!r} is beyond its declared {bound} {real.get(bound)}")
        problems += [f"tick {e.tick} ({e.name}): not in 0..{self.ticks - 1}"
                     for e in self.events if not 0 <= e.tick < self.ticks]
        return problems


@dataclass(frozen=True)
class Firmware:
    """A built firmware image and what the build measured."""

    elf: Path
    sizes: dict[str, int]
    """text, data and bss bytes (arm-none-eabi-size; bss holds the stack)."""
    stack_reserved: int
    frames: dict[str, int] = field(default_factory=dict)
    """-fstack-usage: each function's own frame [bytes], largest first."""
    static_stack: int = 0
    """The deepest call path of main, plus an interrupt's frame and the handler's deepest path,
    over the functions compiled here (-fcallgraph-info); libm and libgcc count 0."""
    uncounted: tuple[str, ...] = ()
    """The functions on those paths without stack information (precompiled libraries)."""
    model_bytes: int = 0
    """sizeof(struct model) on the target: the static instance."""

    def report(self) -> str:
        """The sizes and stack, as the build prints them."""
        largest = ", ".join(f"{name} {size}" for name, size in list(self.frames.items())[:5])
        return (f"{self.elf}: text {self.sizes['text']} B, data {self.sizes['data']} B, bss {self.sizes['bss']} B "
                f"(of which stack {self.stack_reserved} B; the model instance {self.model_bytes} B)\n"
                f"largest stack frames (-fstack-usage, bytes): {largest}\n"
                f"static stack bound: {self.static_stack} B, not counting the precompiled "
                f"{', '.join(name for name in self.uncounted if not name.startswith('__aeabi_'))} and __aeabi_*")


@dataclass(frozen=True)
class FirmwareRun:
    """What the firmware printed under QEMU."""

    theta: np.ndarray
    """theta_1..theta_4 after each tick, shape (ticks, 4)."""
    summary: dict[str, int]
    """The firmware's summary line: ticks, stack_used, tick_counts_max, ..."""
    refusals: tuple[str, ...]

    @property
    def instructions_per_tick(self) -> tuple[float, float, float]:
        """Fewest, mean and most instructions of one tick's interrupt (from SysTick counts
        under -icount; +- one count, :data:`INSTRUCTIONS_PER_COUNT` instructions)."""
        counts = (self.summary["tick_counts_min"], self.summary["tick_counts_total"] / self.summary["ticks"],
                  self.summary["tick_counts_max"])
        return tuple(count * INSTRUCTIONS_PER_COUNT for count in counts)

    def report(self) -> str:
        low, mean, high = self.instructions_per_tick
        return (f"{self.summary['ticks']} ticks; stack used {self.summary['stack_used']} of "
                f"{self.summary['stack_reserved']} B; one tick {low:.0f} / {mean:.0f} / {high:.0f} "
                f"instructions (fewest / mean / most, QEMU -icount)")


def nacpg_description(fmu_dir: Path | None = None) -> ElementTree.Element:
    """NACPG's FMI 2.0 model description, from its pythonfmu build in ``fmu_dir`` (by default
    :func:`~nacpg_cosim.components.build.cache_dir`; built if missing), which the native FMUs
    take theirs from."""
    fmu = build.build_all(fmu_dir, ["python/NACPG"])[0]
    with zipfile.ZipFile(fmu) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def _c_double(value: float) -> str:
    return float(value).hex()  # a C99 hexadecimal literal: exact


def schedule_header(description: ElementTree.Element, schedule: Schedule, model_bytes: int,
                    reload: int = SYSTICK_RELOAD) -> str:
    """``schedule.h``: the schedule as the firmware's data, its events in tick order."""
    def row(tick: int, name: str, value: float) -> str:
        return f"    {{{tick}u, VR_{native_build.c_name(name)}, {_c_double(value)}}}, /* {name} = {value!r} */"

    events = sorted(schedule.events, key=lambda event: event.tick)
    end = "    {END_OF_SETTINGS, 0u, 0.0},"
    identifier = description.find("CoSimulation").get("modelIdentifier")
    return "\n".join([
        f"/* Generated by nacpg_cosim.components.embedded from {identifier}'s model description; do not edit. */",
        f"#define SCHEDULE_TICKS {schedule.ticks}u", f"#define MODEL_BYTES {model_bytes}u",
        f"#define SYSTICK_RELOAD {reload}u", "",
        "static const setting START_SETTINGS[] = {",
        *(row(0, name, value) for name, value in schedule.start), end, "};", "",
        "static const setting SCHEDULE[] = {", *(row(e.tick, e.name, e.value) for e in events), end, "};", ""])


def toolchain_missing() -> list[str]:
    """The programs (and newlib) the build and the run need that are not installed."""
    tools = (COMPILER, "arm-none-eabi-size", "arm-none-eabi-nm", QEMU)
    missing = [tool for tool in tools if shutil.which(tool) is None]
    if COMPILER not in missing:
        found = subprocess.run([COMPILER, *TARGET_FLAGS, "-print-file-name=libc_nano.a"], capture_output=True,
                               text=True)
        if not Path(found.stdout.strip()).is_absolute():  # gcc prints the bare name of what it lacks
            missing.append("newlib (libc_nano.a; Debian: libnewlib-arm-none-eabi)")
    return missing


def _run(command: list[str], what: str, **options) -> subprocess.CompletedProcess:
    try:
        result = subprocess.run(command, capture_output=True, text=True, **options)
    except FileNotFoundError as error:
        raise EmbeddedError(f"{what}: {command[0]} is not installed ({error})") from error
    if result.returncode != 0:
        raise EmbeddedError(f"{what} failed:\n{' '.join(command)}\n{result.stderr}")
    return result


def _model_bytes(work: Path, includes: list[str]) -> int:
    """sizeof(struct model) on the target: the size of an array of that many bytes in a
    translation unit that includes nacpg.c (struct model is private to it)."""
    probe = work / "model_size_probe.c"
    probe.write_text('#include "nacpg.c"\nchar nacpg_model_bytes[sizeof(struct model)];\n')
    target = work / "model_size_probe.o"
    _run([COMPILER, *CFLAGS, *includes, "-c", str(probe), "-o", str(target)],
         "measuring struct model", cwd=work)
    symbols = _run(["arm-none-eabi-nm", "-S", str(target)], "reading the probe").stdout
    found = re.search(r"^\S+ ([0-9a-f]+) \w nacpg_model_bytes$", symbols, re.MULTILINE)
    return int(found.group(1), 16)


def _frames(work: Path) -> dict[str, int]:
    frames = {}
    for su in work.glob("*.su"):
        for line in su.read_text().splitlines():
            location, size, _kind = line.split("\t")
            frames[location.rsplit(":", 1)[-1]] = int(size)
    return dict(sorted(frames.items(), key=lambda item: -item[1]))


def _call_graph(work: Path) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Each function's frame and callees, by name, from the -fcallgraph-info files in ``work``."""
    frames, calls = {}, {}

    def name(title: str) -> str:  # a static function's title is "file:name"
        return title.rsplit(":", 1)[-1]

    for graph in work.glob("*.ci"):
        text = graph.read_text()
        for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]+)"', text):
            size = re.search(r"\\n(\d+) bytes \(static\)", label)
            if size:
                frames[name(title)] = int(size.group(1))
        for source, target in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            calls.setdefault(name(source), set()).add(name(target))
    for callees in calls.values():
        if "__indirect_call" in callees:
            callees.discard("__indirect_call")
            callees.update(INDIRECT_CALLEES)
    return frames, calls


def _deepest(root: str, frames: dict[str, int], calls: dict[str, set[str]], uncounted: set[str],
             on_path: tuple[str, ...] = ()) -> int:
    """The most stack a call of ``root`` takes (the model does not recurse)."""
    if root in on_path:
        raise EmbeddedError(f"recursion through {' -> '.join((*on_path, root))}: no static stack bound")
    if root not in frames:
        uncounted.add(root)
    return frames.get(root, 0) + max((_deepest(callee, frames, calls, uncounted, (*on_path, root))
                                      for callee in calls.get(root, ())), default=0)


def build_firmware(schedule: Schedule, out_dir: Path, description: ElementTree.Element | None = None,
                   stack: int = DEFAULT_STACK) -> Firmware:
    """Compile the firmware for ``schedule`` into ``out_dir`` (``nacpg.elf``); ``description``
    is NACPG's model description (by default from the cached build, :func:`nacpg_description`)."""
    description = nacpg_description() if description is None else description
    problems = schedule.problems(description)
    if problems:
        raise EmbeddedError("the schedule has problems:\n" + "\n".join(f"- {p}" for p in problems))
    out = Path(out_dir).absolute()
    out.mkdir(parents=True, exist_ok=True)
    generated = out / "generated"
    generated.mkdir(exist_ok=True)
    for name, text in native_build.variable_sources(description, description.get("guid")).items():
        (generated / name).write_text(text)  # the table holds the start values and ranges the model reads
    includes = [f"-I{folder}" for folder in (generated, *INCLUDE_DIRS)]
    with tempfile.TemporaryDirectory(prefix="probe-", dir=out) as probe:
        model_bytes = _model_bytes(Path(probe), includes)
    (generated / "schedule.h").write_text(schedule_header(description, schedule, model_bytes))
    elf = out / "nacpg.elf"
    for old in (*out.glob("*.su"), *out.glob("*.ci")):
        old.unlink()
    _run([COMPILER, *CFLAGS, *includes, *LDFLAGS, f"-Wl,--defsym=STACK_SIZE={stack}", f"-Wl,-Map={out / 'nacpg.map'}",
          "-o", str(elf), *map(str, (*FIRMWARE_SOURCES, *MODEL_SOURCES, generated / "variables.c")), "-lm"],
         "compiling the firmware", cwd=out)
    berkeley = _run(["arm-none-eabi-size", str(elf)], "reading the sizes").stdout.splitlines()[1].split()
    sizes = dict(zip(("text", "data", "bss"), map(int, berkeley[:3])))
    frames, calls = _call_graph(out)
    uncounted: set[str] = set()
    bound = (_deepest("reset_handler", frames, calls, uncounted) + EXCEPTION_FRAME
             + _deepest("systick_handler", frames, calls, uncounted))
    return Firmware(elf, sizes, stack, _frames(out), static_stack=bound, uncounted=tuple(sorted(uncounted)),
                    model_bytes=model_bytes)


def linked_symbols(elf: Path) -> set[str]:
    """Every symbol name in the image."""
    listing = _run(["arm-none-eabi-nm", str(elf)], "listing the symbols").stdout
    return {line.split()[-1] for line in listing.splitlines() if line.strip()}


def _theta(fields: list[str]) -> list[float]:
    return [struct.unpack(">d", bytes.fromhex(bits))[0] for bits in fields]


def _qemu_output(elf: Path, timeout: float) -> list[list[str]]:
    """Run ``elf`` on QEMU's mps2-an386 until it exits through semihosting and return what it
    printed, each line split in words; an error if it times out or prints no summary (``S``)."""
    command = [QEMU, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-semihosting-config",
               "enable=on,target=native", "-icount", f"shift={ICOUNT_SHIFT},sleep=off", "-kernel", str(elf)]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as error:
        raise EmbeddedError(f"{elf} did not exit within {timeout} s under {QEMU}") from error
    except FileNotFoundError as error:
        raise EmbeddedError(f"{QEMU} is not installed ({error})") from error
    lines = [line.split() for line in (result.stdout + result.stderr).splitlines()]  # QEMU 7: the console is stderr
    if not any(words[:1] == ["S"] for words in lines):
        raise EmbeddedError(f"{elf} ended (status {result.returncode}) without its summary:\n"
                            f"{result.stdout[-2000:]}{result.stderr[-2000:]}")
    return lines


def run_firmware(elf: Path, timeout: float = 60.0) -> FirmwareRun:
    """Run the firmware ``elf`` under QEMU (``timeout`` seconds at most) and read what it printed."""
    lines = _qemu_output(elf, timeout)
    theta = [_theta(words[2:]) for words in lines if words[:1] == ["T"]]
    summary = next(dict(pair.split("=") for pair in words[1:]) for words in lines if words[:1] == ["S"])
    refusals = tuple(" ".join(words[1:]) for words in lines if words[:1] == ["E"])
    return FirmwareRun(np.array(theta).reshape(-1, 4), {key: int(value) for key, value in summary.items()}, refusals)


PROBED = {"sin": 1, "cos": 1, "exp": 1, "sqrt": 1, "atan2": 2, "hypot": 2, "fmod": 2, "remainder": 2}
"""The libm functions the model calls (fabs and copysign aside, which only move bits) and their arities."""
ARITHMETIC = {"add": operator.add, "multiply": operator.mul, "divide": operator.truediv}
"""libgcc's software double arithmetic, which libm_probe.c calls through functions of these names."""
_PROBE_RANGES = {"sin": ((-4 * math.pi, 4 * math.pi),), "cos": ((-4 * math.pi, 4 * math.pi),),
                 "exp": ((-1.0, 1.0),), "sqrt": ((0.0, 4.0),), "atan2": ((-1.5, 1.5), (-1.5, 1.5)),
                 "hypot": ((-1.5, 1.5), (-1.5, 1.5)), "fmod": ((-20.0, 20.0), (2 * math.pi, 2 * math.pi)),
                 "remainder": ((-20.0, 20.0), (2 * math.pi, 2 * math.pi)),
                 **dict.fromkeys(ARITHMETIC, ((-10.0, 10.0), (0.5, 10.0)))}
"""Where the model calls them: phases and angles, exp of -2 alpha dt and of 0, radii near 1,
a phase modulo 2 pi; state and rates for the arithmetic."""


@dataclass(frozen=True)
class LibmDifference:
    """The firmware's results for one function against the host's, at the same arguments."""

    function: str
    arguments: int
    differing: int
    """How many results are not bit for bit the host's."""
    max_ulps: int
    max_relative: float
    instructions_per_call: float
    """On the Cortex-M4F under QEMU -icount, the probe's loop and call included."""


def probe_arguments(count: int, seed: int = 19) -> dict[str, np.ndarray]:
    """``count`` arguments (rows of two; the second unused by a function of one) for each of
    :data:`PROBED` and :data:`ARITHMETIC`."""
    generator = np.random.default_rng(seed)
    arguments = {}
    for name, ranges in _PROBE_RANGES.items():
        columns = [generator.uniform(low, high, count) for low, high in ranges]
        arguments[name] = np.column_stack([*columns, *([np.zeros(count)] * (2 - len(columns)))])
    return arguments


def host_results(name: str, arguments: np.ndarray) -> np.ndarray:
    """``name`` at each row of ``arguments`` on the host: its C math library (what the native FMU
    calls, through ctypes) or its double arithmetic."""
    if name in ARITHMETIC:
        return ARITHMETIC[name](arguments[:, 0], arguments[:, 1])
    function = getattr(ctypes.CDLL(ctypes.util.find_library("m")), name)
    function.restype = ctypes.c_double
    function.argtypes = [ctypes.c_double] * PROBED[name]
    return np.array([function(*row[:PROBED[name]]) for row in arguments])


def probe_header(arguments: dict[str, np.ndarray]) -> str:
    """``probe_arguments.h`` for libm_probe.c."""
    count = len(next(iter(arguments.values())))
    one = {name: PROBED.get(name) == 1 for name in arguments}
    functions = [f'    {{"{name}", {name if one[name] else "0"}, {"0" if one[name] else name}}},' for name in arguments]
    rows = ["    {" + ", ".join(f"{{{_c_double(a)}, {_c_double(b)}}}" for a, b in arguments[name]) + "},"
            for name in arguments]
    return "\n".join(["/* Generated by nacpg_cosim.components.embedded; do not edit. */",
                      f"#define ARGUMENT_COUNT {count}u",
                      "static const function FUNCTIONS[] = {", *functions, "};",
                      "static const double ARGUMENTS[][ARGUMENT_COUNT][2] = {", *rows, "};", ""])


def libm_differences(out_dir: Path, count: int = 1000, timeout: float = 60.0) -> list[LibmDifference]:
    """Build and run libm_probe.c under QEMU at :func:`probe_arguments` and compare each
    function's results with the host's (:func:`host_results`)."""
    out = Path(out_dir).absolute()
    out.mkdir(parents=True, exist_ok=True)
    arguments = probe_arguments(count)
    (out / "probe_arguments.h").write_text(probe_header(arguments))
    elf = out / "libm_probe.elf"
    _run([COMPILER, *CFLAGS, f"-I{out}", f"-I{FIRMWARE_DIR}", *LDFLAGS, f"-Wl,--defsym=STACK_SIZE={DEFAULT_STACK}",
          "-o", str(elf), *(str(FIRMWARE_DIR / name) for name in ("libm_probe.c", "startup.c", "semihosting.c")),
          "-lm"], "compiling the libm probe", cwd=out)
    lines = _qemu_output(elf, timeout)
    counts = {words[1]: int(words[2], 16) for words in lines if words[:1] == ["C"]}
    results = {name: np.zeros(count) for name in arguments}
    for _, name, index, bits in (words for words in lines if words[:1] == ["R"]):
        results[name][int(index, 16)] = _theta([bits])[0]
    differences = []
    for name, target in results.items():
        host = host_results(name, arguments[name])
        ulps = np.abs(target.view(np.int64) - host.view(np.int64))
        scale = np.where(host != 0.0, np.abs(host), 1.0)
        differences.append(LibmDifference(name, count, int((ulps != 0).sum()), int(ulps.max()),
                                          float((np.abs(target - host) / scale).max()),
                                          counts[name] * INSTRUCTIONS_PER_COUNT / count))
    return differences


def _assignment(text: str) -> tuple[str, float]:
    name, equals, value = text.partition("=")
    if not equals:
        raise argparse.ArgumentTypeError(f"{text!r}: write NAME=VALUE (SI units)")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None


def _event(text: str) -> tuple[float, str, float]:
    time, colon, assignment = text.partition(":")
    try:
        seconds = float(time)
    except ValueError:
        seconds = None
    if not colon or seconds is None:
        raise argparse.ArgumentTypeError(f"{text!r}: write TIME:NAME=VALUE (seconds, SI units)")
    return (seconds, *_assignment(assignment))


def main(argv: list[str] | None = None) -> int:
    """``python -m nacpg_cosim.components.embedded``: build the firmware, print its sizes and
    stack; with ``--run``, run it under QEMU and print its stack high-water mark and timing."""
    parser = argparse.ArgumentParser(prog="python -m nacpg_cosim.components.embedded", description=main.__doc__)
    parser.add_argument("--out", default="build/embedded", help="output folder (default: %(default)s)")
    parser.add_argument("--seconds", type=float, default=10.0, help="ticks to run, in seconds (default: 10)")
    parser.add_argument("--start", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="a start value (SI units), repeatable")
    parser.add_argument("--at", type=_event, action="append", default=[], metavar="TIME:NAME=VALUE",
                        help="set NAME to VALUE before the step from TIME s (a multiple of 10 ms), repeatable")
    parser.add_argument("--stack", type=int, default=DEFAULT_STACK, help="stack bytes (default: %(default)s)")
    parser.add_argument("--run", action="store_true", help="run it under qemu-system-arm and print theta per tick")
    parser.add_argument("--fmu-dir", type=Path,
                        help="where NACPG's pythonfmu build is (or goes), for its model description "
                             "(default: the per-user cache)")
    args = parser.parse_args(argv)
    ticks = round(args.seconds / BASE_STEP)
    schedule = Schedule(ticks, tuple(args.start), tuple(Setting(round(t / BASE_STEP), n, v) for t, n, v in args.at))
    try:
        firmware = build_firmware(schedule, Path(args.out), nacpg_description(args.fmu_dir), args.stack)
        print(firmware.report())
        if args.run:
            run = run_firmware(firmware.elf)
            for tick, theta in enumerate(run.theta, 1):
                print(f"{tick * BASE_STEP:.2f} " + " ".join(f"{value:.17g}" for value in theta))
            print(run.report())
            for refusal in run.refusals:
                print(f"refused: {refusal}", file=sys.stderr)
    except (RuntimeError, OSError) as error:  # EmbeddedError, or the FMU build that gives the description
        print(f"embedded: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
