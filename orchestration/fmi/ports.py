"""Ports: a fixed list of variables of one type, read or written together in one FMI call.

A :class:`Port` holds the ready ctypes arguments of the get and set functions over a numpy
buffer, so the hot loop converts nothing; :class:`StringPort` and :class:`BinaryPort` copy the
FMU's text and bytes out after each read and keep what they write alive. Make one with
:meth:`~nacpg_cosim.orchestration.fmi.instance.FmuInstance.port`.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence

import numpy as np
from fmpy.fmi2 import fmi2ValueReference

from nacpg_cosim.orchestration.fmi.interface import FMI2, FMI3, FmiInterface

VALUE_DTYPES: dict[tuple[str, str], np.dtype | None] = {
    **{("2.0", t): np.dtype(d) for t, d in (("Real", "float64"), ("Integer", "int32"),
                                             ("Boolean", "int32"))},
    **{("3.0", t): np.dtype(t.lower()) for t in ("Float64", "Float32", *(
        f"{sign}Int{bits}" for sign in ("", "U") for bits in (8, 16, 32, 64)))},
    ("3.0", "Boolean"): np.dtype(np.bool_), ("2.0", "String"): None, ("3.0", "String"): None,
}
"""The numpy type of a get/set accessor's values (fmi2Boolean is a C int), by FMI version;
None for String, read as Python text."""
SIGNAL_TYPES = ("Real", "Float64")
"""The types of the master's float64 signals, its hot path: the default port's."""
HEX_PREFIX = "0x"
"""How Binary values are written, in the CSV and in scenarios: 0x then two hex digits a byte."""

PortCall = Callable[["Port"], None]
"""A get or set function of a port: a status above Warning raises FmuCallError."""


def hex_text(data: bytes) -> str:
    """A Binary value as the master writes it: ``0x`` then two hex digits a byte."""
    return HEX_PREFIX + data.hex()


def value_count(value_references: Sequence[int], sizes: Sequence[int] | None) -> int:
    """How many values a port of ``value_references`` holds: one per element of each (``sizes``,
    default one each)."""
    return len(value_references) if sizes is None else sum(sizes)


class Port:
    """A fixed list of variables of one accessor type (Real, Integer, ... in FMI 2; Float64,
    Int8, ... in FMI 3) read or written together through a numpy buffer of that type; make it
    with :meth:`FmuInstance.port`.

    ``values`` may be a view into a larger array, so that the master keeps all its float64
    signals in one place; it must be contiguous and of the accessor's type. An FMI 3 array
    takes as many consecutive values as it has elements (``sizes``: per value reference,
    default 1).
    """

    def __init__(self, value_references: Sequence[int], values: np.ndarray,
                 interface: FmiInterface = FMI2, accessor: str | None = None,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = accessor or interface.real_accessor
        dtype = VALUE_DTYPES[(interface.version, self.accessor)]
        if values.dtype != dtype or not values.flags.c_contiguous or values.ndim != 1:
            raise ValueError(f"a {self.accessor} port needs a contiguous 1-d {dtype} buffer")
        self._bind(value_references, values, interface,
                   values.ctypes.data_as(ctypes.POINTER(np.ctypeslib.as_ctypes_type(dtype))), sizes)

    def _bind(self, value_references: Sequence[int], values, interface: FmiInterface,
              pointer, sizes: Sequence[int] | None) -> None:
        if len(values) != value_count(value_references, sizes):
            raise ValueError("a port needs one value per element of each value reference")
        if len(values) != len(value_references) and not interface.values_counted:
            raise ValueError(f"FMI {interface.version} has no arrays: one value per value reference")
        self.size = len(value_references)
        """How many value references."""
        self.value_count = len(values)
        """How many values: one per element of each."""
        self.count = ctypes.c_size_t(self.size)
        self.value_references = (fmi2ValueReference * self.size)(*value_references)
        self.values = values
        self.pointer = pointer
        self.arguments = (self.value_references, self.count, self.pointer,
                          *((ctypes.c_size_t(self.value_count),) if interface.values_counted else ()))
        """The get/set function's arguments after the instance."""
        self.traced_arguments = (self.value_references, self.size, self.pointer,
                                 *((self.value_count,) if interface.values_counted else ()))
        """The same with the counts as ints, which fmpy's call tracing needs."""


class StringPort(Port):
    """A :class:`Port` of String variables: ``values`` is a list of str, copied from the FMU's
    buffers after each read (they are the FMU's until its next call) and encoded before each
    write."""

    def __init__(self, value_references: Sequence[int], interface: FmiInterface = FMI2,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = "String"
        count = value_count(value_references, sizes)
        self._buffer = (ctypes.c_char_p * count)()
        self._bind(value_references, [""] * count, interface, self._buffer, sizes)

    def decode(self) -> None:
        """After a read: the FMU's strings into ``values``."""
        self.values[:] = [(text or b"").decode("utf-8", errors="replace") for text in self._buffer]

    def encode(self) -> None:
        """Before a write: ``values`` into the buffer (which keeps the bytes alive)."""
        for position, text in enumerate(self.values):
            self._buffer[position] = str(text).encode("utf-8")


class BinaryPort(StringPort):
    """A :class:`Port` of FMI 3 Binary variables: ``values`` is a list of hex text
    (:func:`hex_text`), copied from the FMU's buffers after each read and turned into bytes,
    which the port keeps alive, before each write. fmi3Get/SetBinary take the values' sizes
    before the values."""

    def __init__(self, value_references: Sequence[int], interface: FmiInterface = FMI3,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = "Binary"
        count = value_count(value_references, sizes)
        self._buffer = (ctypes.POINTER(ctypes.c_uint8) * count)()
        self._sizes = (ctypes.c_size_t * count)()
        self._written: list[ctypes.Array | None] = [None] * count
        self._bind(value_references, [HEX_PREFIX] * count, interface, self._buffer, sizes)
        values_count = ctypes.c_size_t(self.value_count)
        self.arguments = (self.value_references, self.count, self._sizes, self._buffer, values_count)
        self.traced_arguments = (self.value_references, self.size, self._sizes, self._buffer,
                                 self.value_count)

    def decode(self) -> None:
        self.values[:] = [hex_text(ctypes.string_at(pointer, size) if pointer else b"")
                          for pointer, size in zip(self._buffer, self._sizes)]

    def encode(self) -> None:
        for position, text in enumerate(self.values):
            data = bytes.fromhex(text[len(HEX_PREFIX):])
            self._written[position] = kept = (ctypes.c_uint8 * max(len(data), 1)).from_buffer_copy(
                data.ljust(1, b"\0"))
            self._buffer[position] = ctypes.cast(kept, ctypes.POINTER(ctypes.c_uint8))
            self._sizes[position] = len(data)
