"""Build the project's FMUs: of each component a native FMI 2.0, a native FMI 3.0 and a python flavour.

- **native** (``NACPG.fmu``, ``HopfCPG.fmu``, ``RoboticFish.fmu``, ``HeadingController.fmu``): the
  component's C model behind the FMI 2.0 wrapper of ``components/fmu_native``, compiled here for every
  platform whose compiler is installed (x86_64 Linux, x86_64 Windows, aarch64 Linux), with its sources inside
  (:mod:`nacpg_cosim.components.native_build`). No Python in the FMU or needed by the host: the FMUs to drop
  into other tools, and the default of every scenario.
- **native FMI 3.0** (``fmi3/NACPG.fmu``, ...): the same C model and the same core behind the
  FMI 3.0 co-simulation wrapper, with the same variables (and value references) and the same
  outputs bit for bit; ``sources/buildDescription.xml`` says how to compile it again.
- **python** (``python/NACPG.fmu``, ...): the pythonfmu slave over the pure Python model, the
  readable reference. The slaves complete their own model descriptions (units, ranges,
  InitialUnknowns; see ``fmu_support``), so a build is pythonfmu's, run in a child interpreter.
  The native flavours take their model descriptions from this one, so they are interchangeable.

A built-in component's name is its FMU's path under the output folder (by default the per-user
cache, :func:`cache_dir`) without ``.fmu``; scenarios
refer to them by it (``fmu: NACPG``, ``fmu: python/NACPG``, ``fmu: fmi3/NACPG``). Each FMU carries a digest of the
sources it was built from (``resources/sources.sha256``): :func:`is_current` tells a stale build.

Builds are safe to run at once from several processes (sweep workers, test sessions, RL envs
that find the cache empty): each FMU is packed in a temporary folder beside its target and moved
into place with :func:`os.replace`, so no reader sees half a zip, and :func:`build_lock` (a
``flock`` on ``.build.lock`` in the output folder) makes the others wait; one that finds the FMU
built, from the same sources, while it waited does not build it again.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import functools
import hashlib
import importlib.util
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import platformdirs

from nacpg_cosim.components import native_build
from nacpg_cosim.orchestration.locks import open_lock

logger = logging.getLogger(__name__)

COMPONENTS_DIR = Path(resources.files("nacpg_cosim.components"))
"""The repository's ``components/``, installed as ``nacpg_cosim.components``: the slaves, the C
sources and ``fmu_support``, as data."""
DIGEST_ENTRY = "resources/sources.sha256"
LOCK_FILE = ".build.lock"
"""The lock file of an output folder (see :func:`build_lock`)."""


@dataclass(frozen=True)
class Component:
    """One FMU of the project: its slave script and the folders shipped beside it."""

    name: str
    """Model name, which is also the FMU's file name and the slave's class name."""
    script: Path
    """The pythonfmu slave script."""
    project_files: tuple[Path, ...] = field(default=())
    """Packages copied into the FMU's resources, importable by the script."""
    handles_state: bool = False
    """The slave implements snapshot/restore: declare canGetAndSetFMUstate."""
    prepare: tuple[str, ...] = field(default=())
    """Arguments to the Python interpreter, run in the staging folder after the project files
    are copied there and before the FMU is packed (e.g. to compile a kernel into a package)."""
    native_sources: tuple[Path, ...] = field(default=())
    """The C model (model.h's functions) of the native flavour; empty for a pythonfmu FMU."""
    folder: str = ""
    """Where under the output folder the FMU goes."""
    fmi_version: str = "2.0"
    """The FMI version of a native FMU ("2.0" or "3.0"); a pythonfmu FMU is FMI 2.0."""

    @property
    def key(self) -> str:
        """The built-in name: the FMU's path under the output folder, without ``.fmu``."""
        return f"{self.folder}/{self.name}" if self.folder else self.name

    def python_twin(self) -> Component:
        """The pythonfmu flavour of a native component, whose model description it takes."""
        return dataclasses.replace(self, native_sources=(), folder="python", fmi_version="2.0")

    def fmi3(self) -> Component:
        """The FMI 3.0 flavour of a native component: the same C model behind the FMI 3.0 wrapper."""
        return dataclasses.replace(self, folder="fmi3", fmi_version="3.0")


def _support() -> Path:
    return COMPONENTS_DIR / "fmu_support"


def model_package(name: str) -> Path:
    """The folder of the pure model package ``nacpg_cosim.<name>`` (``nacpg``, ``fish``), which an
    FMU bundles under its own name: installed once, as that package, and found without importing it."""
    return Path(importlib.util.find_spec(f"nacpg_cosim.{name}").submodule_search_locations[0])


def _cpg(name: str, script: str, model: str, *shared: Path) -> Component:
    folder = COMPONENTS_DIR / "nacpg_fmu"
    sources = (*(folder / "native" / file for file in (model, "cpg_common.c", "cpg_common.h")), *shared)
    return Component(name, folder / script, (model_package("nacpg"), folder / "cpg_slave.py", _support()),
                     handles_state=True, native_sources=sources)


_FISH = COMPONENTS_DIR / "fish_fmu"
_FISH_MODEL = model_package("fish")
_HEADING = COMPONENTS_DIR / "heading_fmu"
_NATIVE = (
    _cpg("NACPG", "nacpg_slave.py", "nacpg.c"),
    _cpg("HopfCPG", "hopf_slave.py", "hopf.c", native_build.REALS_ONLY),
    Component(
        "RoboticFish",
        _FISH / "fish_slave.py",
        (_FISH_MODEL, _support()),
        handles_state=True,
        prepare=("-m", "fish.kernel", "fish"),
        native_sources=(_FISH / "native" / "fish.c", _FISH_MODEL / "kernel.c", _FISH_MODEL / "kernel.h",
                        native_build.REALS_ONLY),
    ),
    Component(
        "HeadingController",
        _HEADING / "heading_slave.py",
        (model_package("heading"), _support()),
        handles_state=True,
        native_sources=(_HEADING / "native" / "heading.c", native_build.REALS_ONLY),
    ),
)
COMPONENTS: dict[str, Component] = {
    component.key: component for native_one in _NATIVE
    for component in (native_one, native_one.python_twin(), native_one.fmi3())
}
"""The built-in components by name (``NACPG``, ``python/NACPG``, ``fmi3/NACPG``, ...); scenarios use
these names."""


def source_digest(component: Component) -> str:
    """SHA-256 of the script, every project file and the prepare step, in a stable order; for a
    native component also of its FMI version, its C sources, the wrapper's and the core's and the
    compiler flags of every platform."""
    digest = hashlib.sha256(" ".join([*component.prepare, str(component.handles_state)]).encode())
    for root in (component.script, *component.project_files):
        files = sorted(root.rglob("*")) if root.is_dir() else [root]
        for path in files:
            if path.is_file() and "__pycache__" not in path.parts and path.suffix not in (".pyc", ".so"):
                digest.update(str(path.relative_to(root.parent)).encode())
                digest.update(path.read_bytes())
    if component.native_sources:
        flags = (flag for platform in native_build.PLATFORMS.values() for flag in (platform.name, *platform.link_flags))
        digest.update(" ".join((f"FMI {component.fmi_version}", *native_build.CFLAGS, *flags)).encode())
        for path in (*native_build.wrapper_sources(component.fmi_version), *component.native_sources):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.cache
def cache_dir() -> Path:
    """The per-user cache of the built-in FMUs (``~/.cache/nacpg-cosim/fmus/<key>`` on Linux): one
    folder for each state of the sources, keyed by their digests, so neither the working directory
    nor another version of the package matters. Where ``orchestrate run`` and the Python API look
    for the built-in FMUs, and build them on demand, when no folder is given (a ``None`` folder).

    Hashing the sources reads them all, so it is done on the first call, not at import, and once
    per process."""
    key = hashlib.sha256(" ".join(source_digest(component) for component in COMPONENTS.values()).encode())
    return Path(platformdirs.user_cache_dir("nacpg-cosim")) / "fmus" / key.hexdigest()[:16]


def fmu_folder(fmu_dir: str | Path | None) -> Path:
    """``fmu_dir`` as a path, :func:`cache_dir` if it is None."""
    return cache_dir() if fmu_dir is None else Path(fmu_dir)
EXPORT_DIR = Path("build") / "fmus"
"""Where ``orchestrate build`` writes when no folder is given: in the working directory, the FMUs
to drop into other tools."""


@dataclass(frozen=True)
class BuiltinLocator:
    """The project's :data:`~nacpg_cosim.orchestration.system.Locator`: a built-in name
    (:data:`COMPONENTS`) gives its FMU in ``fmu_dir``, built there first when missing or built
    from other sources (unless ``build_missing`` is False); any other spec gives None. What
    ``orchestrate``, ``cpg-rl``, the RL env and the benchmarks pass to ``resolve``. A native FMU
    it builds has this machine's binary only (``orchestrate build`` makes the FMUs for others).
    ``fmu_dir`` None is :func:`cache_dir`, resolved when the locator is made."""

    fmu_dir: Path | None = None
    build_missing: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "fmu_dir", fmu_folder(self.fmu_dir))

    @property
    def names(self) -> tuple[str, ...]:
        """The names this locator knows."""
        return tuple(COMPONENTS)

    def __call__(self, spec: str) -> Path | None:
        component = COMPONENTS.get(spec)
        if component is None:
            return None
        path = Path(self.fmu_dir) / f"{spec}.fmu"
        if is_current(component, path):
            return path
        state = "built from other sources" if path.exists() else "not built"
        if not self.build_missing:
            raise LookupError(f"built-in component {spec} is {state} ({path}); run `orchestrate build`")
        logger.info("%s is %s: building it into %s", spec, state, self.fmu_dir)
        try:
            build_all(Path(self.fmu_dir), [spec], (native_build.host_platform(),))  # what runs here, soonest
        except (RuntimeError, OSError) as error:
            raise LookupError(f"built-in component {spec} is {state} ({path}) and building it "
                              f"failed: {str(error).strip().splitlines()[-1]}") from error
        return path


def is_current(component: Component, fmu: Path, platforms: tuple[str, ...] | None = None) -> bool:
    """True if ``fmu`` was built from the sources ``component`` has now and, for a native
    component, has binaries for exactly ``platforms`` (when given) or at least for this machine."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            if archive.read(DIGEST_ENTRY).decode().strip() != source_digest(component):
                return False
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    if not component.native_sources:
        return True
    built = native_build.binary_platforms(fmu, component.fmi_version)
    return built == set(platforms) if platforms else native_build.host_platform() in built


@contextlib.contextmanager
def build_lock(out_dir: Path) -> Iterator[None]:
    """Hold the output folder's build lock (an exclusive ``flock`` on its ``.build.lock``), which
    every build into that folder takes; the folder is made if missing."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open_lock(out_dir / LOCK_FILE) as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _identity(path: Path) -> tuple[int, int] | None:
    """Which file ``path`` is now (inode, modification time), None if missing: an FMU moved into
    place by another build is a new file."""
    try:
        status = path.stat()
    except FileNotFoundError:
        return None
    return status.st_ino, status.st_mtime_ns


def build_component(component: Component, out_dir: Path, platforms: tuple[str, ...] | None = None) -> Path:
    """Build one FMU into ``out_dir`` (under its folder) and return its path; a native one with a
    binary for each of ``platforms`` (by default every platform whose compiler is installed).

    Under the folder's :func:`build_lock`; if another process built the FMU from the same
    sources while this one waited for the lock, that FMU is kept. A native component needs its
    python twin's model description: that FMU is built too, unless it is current.
    """
    fmu = Path(out_dir) / f"{component.key}.fmu"
    before = _identity(fmu)
    with build_lock(Path(out_dir)):
        return _build_unless_built_meanwhile(component, Path(out_dir), before, _platforms(platforms))


def _platforms(platforms: tuple[str, ...] | None) -> tuple[str, ...]:
    """The platforms asked for, by default every platform whose compiler is installed."""
    return tuple(platforms) if platforms else tuple(native_build.available_platforms()[0])


def _build_unless_built_meanwhile(component: Component, out_dir: Path, before: tuple[int, int] | None,
                                  platforms: tuple[str, ...]) -> Path:
    """Build, unless the FMU is no longer the file ``before`` and is current, with binaries for
    exactly ``platforms``: another process built it while this one waited for the lock."""
    fmu = out_dir / f"{component.key}.fmu"
    if _identity(fmu) != before and is_current(component, fmu, platforms):
        logger.info("%s was built by another process meanwhile", fmu)
        return fmu
    return _build_locked(component, out_dir, platforms)


def _build_locked(component: Component, out_dir: Path, platforms: tuple[str, ...]) -> Path:
    if component.native_sources:
        twin = component.python_twin()
        python_fmu = out_dir / f"{twin.key}.fmu"
        if not is_current(twin, python_fmu):
            _build_locked(twin, out_dir, platforms)
        fmu = out_dir / f"{component.key}.fmu"
        native_build.build_native(python_fmu, component.native_sources, source_digest(component), fmu, DIGEST_ENTRY,
                            component.fmi_version, platforms)
        logger.info("built %s", fmu)
        return fmu
    return _build_python(component, out_dir / component.folder)


def _build_python(component: Component, out_dir: Path) -> Path:
    """The pythonfmu build, into a temporary folder beside the target, then moved into place.

    The project files are staged in a scratch folder, which is the child interpreters'
    ``PYTHONPATH``: the slave scripts import the bundled names (``nacpg``, ``fish``,
    ``fmu_support``), which exist only there and inside the FMU; the host's copies are
    ``nacpg_cosim.*``. The pythonfmu builder imports the slave script to read its variables, so
    the build runs in a child interpreter, and the caller's ``sys.modules`` never holds a slave.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="nacpg_build_") as scratch, \
            tempfile.TemporaryDirectory(prefix=f".{component.name}-", dir=out_dir.absolute()) as packing:
        staged = []
        for source in component.project_files:
            target = Path(scratch) / source.name
            if source.is_dir():
                shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            else:
                shutil.copy2(source, target)
            staged.append(str(target))
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [scratch, *filter(None, [os.environ.get("PYTHONPATH")])])}
        if component.prepare:
            _run_checked([sys.executable, *component.prepare], component, "preparing", scratch, environment)
        command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(component.script.absolute()),
                   "-d", packing, *(["--handle-state"] if component.handles_state else []), *staged]
        _run_checked(command, component, "building", scratch, environment)
        packed = Path(packing) / f"{component.name}.fmu"
        with zipfile.ZipFile(packed, "a") as archive:
            archive.writestr(DIGEST_ENTRY, source_digest(component) + "\n")
        fmu = out_dir / packed.name
        os.replace(packed, fmu)
    logger.info("built %s", fmu)
    return fmu


def _run_checked(command: list[str], component: Component, stage: str, cwd: str, environment: dict[str, str]) -> None:
    """Run ``command``; log its output, and raise with it if it fails."""
    result = subprocess.run(command, capture_output=True, text=True, cwd=cwd, env=environment)
    if result.returncode != 0:
        raise RuntimeError(
            f"{stage} {component.name}.fmu failed:\n{result.stdout}\n{result.stderr}"
        )
    if result.stdout.strip():
        logger.info("%s %s: %s", stage, component.name, result.stdout.strip())


def build_all(out_dir: Path | None = None, names: list[str] | None = None,
              platforms: tuple[str, ...] | None = None) -> list[Path]:
    """Build the named components (all by default) into ``out_dir`` (by default :func:`cache_dir`)
    and return the FMU paths; the native ones with a binary for each of ``platforms`` (names of
    :func:`native_build.known_platforms`; by default every platform whose compiler is installed)."""
    selected = names or list(COMPONENTS)
    unknown = [name for name in selected if name not in COMPONENTS]
    if unknown:
        raise KeyError(f"unknown component(s) {unknown}; known: {sorted(COMPONENTS)}")
    unknown = [name for name in platforms or () if name not in native_build.known_platforms()]
    if unknown:
        raise KeyError(f"unknown platform(s) {unknown}; known: {list(native_build.known_platforms())}")
    chosen = _platforms(platforms)
    # python twins first: a native build then finds its twin current instead of building it again
    ordered = sorted(selected, key=lambda name: not name.startswith("python/"))
    out = fmu_folder(out_dir)
    before = {name: _identity(out / f"{name}.fmu") for name in ordered}  # before waiting for the lock
    with build_lock(out):
        built = {name: _build_unless_built_meanwhile(COMPONENTS[name], out, before[name], chosen) for name in ordered}
    return [built[name] for name in selected]
