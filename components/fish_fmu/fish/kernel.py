"""Compile and load the C kernel (kernel.c) with the system C compiler and ctypes.

:func:`locate_kernel` looks, in this order, for

1. the library shipped beside this file (``orchestrate build`` compiles it into the FMU);
2. the per-user cache (platformdirs': ``~/.cache/nacpg-cosim/`` on Linux, ``$XDG_CACHE_HOME``
   honoured), compiling it there on first use;

and returns None with a logged warning when neither works (no compiler), so callers fall back
to the numpy reference in :mod:`fish.model`. The library's file name carries a hash of the source
and compiler flags, so a stale build is never loaded for a changed kernel. :func:`load_kernel`,
which the swimmers use, does this once per process.

``python -m fish.kernel FOLDER`` compiles the library into FOLDER; the FMU build runs it on the
staged copy of this package, so the FMU ships a ready library.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

logger = logging.getLogger(__name__)

SOURCE = Path(__file__).with_name("kernel.c")
HEADER = SOURCE.with_name("kernel.h")
PORTABLE_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off")
"""The project's one set of C code-generation flags, for the kernel and for every native FMU of
every platform (``nacpg_cosim.components.native_build`` takes them from here, since this package
also travels alone inside the pythonfmu FMU): no -ffast-math, no fused multiply-add, no -march, so
each platform computes the same IEEE operations and the binary runs on any machine of its kind."""
FLAGS = (*PORTABLE_FLAGS, "-fPIC", "-shared")
"""The kernel's: the portable flags, as a shared library for ctypes."""


class KernelBuildError(RuntimeError):
    """The kernel could not be compiled."""


@dataclass(frozen=True)
class Kernel:
    """A loaded kernel library and where it came from."""

    library: ctypes.CDLL
    path: Path
    origin: str
    """"shipped" (beside this file), "cache" (found in the user cache) or "compiled" (just built)."""
    compile_seconds: float = 0.0
    """Time spent compiling during this load [s]; 0 when an existing library was used."""


def library_name() -> str:
    """File name of the library for the current source, header and flags."""
    digest = hashlib.sha256(SOURCE.read_bytes() + HEADER.read_bytes() + " ".join(FLAGS).encode()).hexdigest()[:16]
    return f"fish_kernel_{digest}.so"


def cache_dir() -> Path:
    """Per-user folder for compiled kernels."""
    # Imported here: an FMU ships a compiled kernel and needs the cache only if that one fails to load.
    import platformdirs

    return Path(platformdirs.user_cache_dir("nacpg-cosim"))


def find_compiler() -> str | None:
    """$CC, else cc, else gcc; None if there is none."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compile_kernel(target: Path) -> float:
    """Compile kernel.c into ``target`` (atomically) and return the seconds it took."""
    compiler = find_compiler()
    if compiler is None:
        raise KernelBuildError("no C compiler found ($CC, cc or gcc)")
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, scratch = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(handle)
    started = time.perf_counter()
    try:
        result = subprocess.run([compiler, *FLAGS, "-o", scratch, str(SOURCE), "-lm"],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise KernelBuildError(f"{compiler} failed on {SOURCE}:\n{result.stderr}")
        os.replace(scratch, target)
    finally:
        if os.path.exists(scratch):
            os.remove(scratch)
    return time.perf_counter() - started


def _open(path: Path, origin: str, compile_seconds: float = 0.0) -> Kernel:
    library = ctypes.CDLL(str(path))
    pointer, real, integer = ctypes.c_void_p, ctypes.c_double, ctypes.c_int
    library.fish_rhs.argtypes = (pointer,) * 4
    library.fish_evaluate.argtypes = (pointer,) * 5
    library.fish_outputs.argtypes = (pointer,) * 4
    library.fish_advance.argtypes = (pointer, pointer, pointer, real, integer, integer, pointer)
    library.fish_integrate.argtypes = (pointer, pointer, pointer, real, real, pointer)
    for function in (library.fish_rhs, library.fish_evaluate, library.fish_outputs,
                     library.fish_advance, library.fish_integrate):
        function.restype = integer
    return Kernel(library, path, origin, compile_seconds)


@functools.cache
def load_kernel() -> Kernel | None:
    """The kernel of this process: located (or compiled) by :func:`locate_kernel` once, then
    shared by every swimmer.

    Once per process also because an FMU host keeps the first FMU instance's copy of this
    package in ``sys.modules``: later instances run it even after its folder was deleted.
    """
    return locate_kernel()


def locate_kernel() -> Kernel | None:
    """The kernel library, compiled into the cache if needed; None if it cannot be had."""
    name = library_name()
    shipped = SOURCE.with_name(name)
    if shipped.exists():
        try:
            return _open(shipped, "shipped")
        except OSError as error:
            logger.warning("shipped fish kernel %s does not load (%s); trying the cache", shipped, error)
    cached = cache_dir() / name
    if cached.exists():
        try:
            return _open(cached, "cache")
        except OSError as error:
            logger.warning("cached fish kernel %s does not load (%s); recompiling", cached, error)
    try:
        seconds = compile_kernel(cached)
        kernel = _open(cached, "compiled", seconds)
    except (KernelBuildError, OSError) as error:
        logger.warning("fish kernel unavailable, using the slow numpy reference: %s", error)
        return None
    logger.info("compiled the fish kernel into %s in %.2f s", cached, seconds)
    return kernel


def main(argv: list[str]) -> None:
    """Compile the library into the folder given as the only argument and say how long it took."""
    if len(argv) != 1:
        raise SystemExit("usage: python -m fish.kernel FOLDER")
    target = Path(argv[0]) / library_name()
    seconds = compile_kernel(target)
    print(f"compiled {target} in {seconds:.3f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
