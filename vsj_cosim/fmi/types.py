"""The one table of FMI 2.0 status names and the one table of FMI 2.0 variable types.

Every module that names a status or maps a variable type to what is stored and exchanged takes it
from here (the stepping plan, the value store, parameter setting, scenario checks, error messages)."""
from __future__ import annotations

import ctypes

# fmi2Status values (fmi2FunctionTypes.h) -> their names.
STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def status_name(status: int) -> str:
    return STATUS_NAMES.get(status, f"status {status}")


# FMI 2.0 variable type -> the base type it is stored, exchanged and set as (Enumeration is an Integer).
BASE_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}
# The types the steppers exchange and record; the position is the type code of fastloop.h.
STEPPED = ("Real", "Integer", "Boolean")
TYPE_CODES = {t: STEPPED.index(b) for t, b in BASE_TYPE.items() if b in STEPPED}
# Stepped base type -> (ctypes element, fmi2 get function, fmi2 set function).
STORAGE = {
    "Real": (ctypes.c_double, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (ctypes.c_int, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (ctypes.c_int, "fmi2GetBoolean", "fmi2SetBoolean"),
}
NUMERIC = ("Real", "Integer", "Enumeration")  # the types with min/max


def base_type(t: str) -> str:
    """The base type of an FMI type name (unknown names are returned as they are)."""
    return BASE_TYPE.get(t, t)
