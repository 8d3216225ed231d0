"""What differs between FMI 2.0 and FMI 3.0 for this master: function names, argument lists and
the binaries/ folder of this host.

FMI's camelCase stays inside this package.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmpy import platform as FMPY_FMI2_PLATFORM
from fmpy import platform_tuple as FMI3_PLATFORM
from fmpy import sharedLibraryExtension

LIBRARY_EXTENSION = sharedLibraryExtension
"""The file extension of an FMU's library on this host: ``.so``, ``.dll``, ``.dylib``."""

FMI2_PLATFORM = FMI3_PLATFORM if FMI3_PLATFORM.startswith("aarch64-") else FMPY_FMI2_PLATFORM
"""The binaries/ folder of an FMI 2.0 FMU for this host: the standard's ``linux64``, ``win64``,
...; FMI 2.0 names no ARM platform, so there FMI 3.0's tuple (``aarch64-linux``), as the Reference
FMUs do. fmpy 0.3.32 looks in ``linux64`` on ARM too, so an instance names its library itself."""


@dataclass(frozen=True)
class FmiInterface:
    """What differs between FMI 2.0 and 3.0 for this master: names and argument lists."""

    version: str
    prefix: str
    get_real: str
    set_real: str
    values_counted: bool
    """FMI 3's get and set take the number of values after the values."""
    enumeration_accessor: str
    """The get/set function suffix for Enumeration variables."""

    @property
    def do_step(self) -> str:
        return f"{self.prefix}DoStep"

    @property
    def real_accessor(self) -> str:
        return self.get_real.removeprefix(f"{self.prefix}Get")

    @property
    def platform(self) -> str:
        """The binaries/ folder this host loads: ``linux64`` (FMI 2), ``x86_64-linux`` (FMI 3)."""
        return FMI3_PLATFORM if self.prefix == "fmi3" else FMI2_PLATFORM

    def accessor(self, variable_type: str) -> str:
        """``Real``, ``Float64``, ... : the suffix of the get/set functions of a type."""
        return self.enumeration_accessor if variable_type == "Enumeration" else variable_type


FMI2 = FmiInterface("2.0", "fmi2", "fmi2GetReal", "fmi2SetReal", False, "Integer")
FMI3 = FmiInterface("3.0", "fmi3", "fmi3GetFloat64", "fmi3SetFloat64", True, "Int64")
INTERFACES = {interface.version: interface for interface in (FMI2, FMI3)}
