"""The one table of FMI status names and the one table of FMI variable types (FMI 2.0 and 3.0).

Every module that names a status or maps a variable type to what is stored and exchanged takes it
from here (the stepping plan, the value store, parameter setting, scenario checks, error messages).

Two levels: a variable's *base type* (Real, Integer, Boolean, String, Binary) decides what can be
connected to what and which value store of the steppers holds it; its *kind* (KINDS) is the native
type of the fmi2Get/Set or fmi3Get/Set call that exchanges it. FMI 2.0 variables have the kinds
Real, Integer and Boolean only, so an FMI 2.0 run makes exactly the calls it always made."""
from __future__ import annotations

import ctypes

# fmi2Status / fmi3Status values (the same numbers for 0..4) -> their names.
STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
# A status the Python stepper's do_step returns when an FMU asks to end the run (FMI 3.0 fmi3DoStep's
# terminateSimulation, FMI 2.0 fmi2Discard with fmi2Terminated, a Model Exchange FMU's terminateSimulation):
# not an FMI status.
TERMINATED = 100


def status_name(status: int, function: str = "") -> str:
    """The status's name in the FMI version of `function` ("fmi1DoStep" -> fmi1Error; "fmi3GetUInt32" -> fmi3Error;
    FMI 1.0, 2.0 and 3.0 number their statuses alike); FMI 2.0's names without a function."""
    name = STATUS_NAMES.get(status, f"status {status}")
    if function[:4] in ("fmi1", "fmi3") and name.startswith("fmi2") and not (function[:4] == "fmi3" and status == 5):
        return function[:4] + name[4:]
    return name


# FMI variable type -> the base type it is stored, exchanged and set as (Enumeration is an Integer).
BASE_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String",
             # FMI 3.0
             "Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
             "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
             "Binary": "Binary"}
# The base types the steppers exchange and record; the position is the store code of fastloop.h.
STEPPED = ("Real", "Integer", "Boolean")
# Kinds: the native type of one get/set call; the position is the kind code of fastloop.h. The first
# three are FMI 2.0's Real/Integer/Boolean and FMI 3.0's Float64/Int32/Boolean.
KINDS = ("Real", "Integer", "Boolean", "Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64")
KIND_STORE = (0, 1, 2, 0, 1, 1, 1, 1, 1, 1, 1)  # kind code -> store code (position in STEPPED)
TYPE_CODES = {t: STEPPED.index(b) for t, b in BASE_TYPE.items() if b in STEPPED and t in ("Real", "Integer",
                                                                                        "Enumeration", "Boolean")}
# The range of the master's integer store (STORAGE's C int): every integer kind is carried in it.
INT_STORE_RANGE = (-2 ** 31, 2 ** 31 - 1)
# Stepped base type -> (ctypes element, fmi2 get function, fmi2 set function).
STORAGE = {
    "Real": (ctypes.c_double, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (ctypes.c_int, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (ctypes.c_int, "fmi2GetBoolean", "fmi2SetBoolean"),
}
# Kind -> (ctypes element of the FMI 3.0 call, fmi3 type name in fmi3Get<T>/fmi3Set<T>).
FMI3_KINDS = {
    "Real": (ctypes.c_double, "Float64"), "Integer": (ctypes.c_int32, "Int32"), "Boolean": (ctypes.c_bool, "Boolean"),
    "Float32": (ctypes.c_float, "Float32"), "Int8": (ctypes.c_int8, "Int8"), "UInt8": (ctypes.c_uint8, "UInt8"),
    "Int16": (ctypes.c_int16, "Int16"), "UInt16": (ctypes.c_uint16, "UInt16"), "UInt32": (ctypes.c_uint32, "UInt32"),
    "Int64": (ctypes.c_int64, "Int64"), "UInt64": (ctypes.c_uint64, "UInt64"),
}
NUMERIC = ("Real", "Integer", "Enumeration", "Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32",
           "UInt32", "Int64", "UInt64")  # the types with min/max


def base_type(t: str) -> str:
    """The base type of an FMI type name (unknown names are returned as they are)."""
    return BASE_TYPE.get(t, t)


def kind_of(t: str, fmi_version: int) -> str:
    """The kind (native call type) of a stepped variable of FMI type `t` in an FMU of `fmi_version`."""
    if fmi_version < 3:  # FMI 1.0 and 2.0: Real, Integer, Boolean (FMI 1.0's fmi1Boolean is a char)
        return BASE_TYPE[t]
    return {"Float64": "Real", "Int32": "Integer", "Enumeration": "Int64"}.get(t, t)
