"""Fuzzer of FMI call sequences and values for the VSJ FMUs (FMI 2.0 and 3.0): random call orders,
random value references and accessor types, NaN/Inf/huge values, step sizes from 5e-324 to 1e308,
FMU states of other models and crafted serialized states (fields overwritten, checksum recomputed; integer
limits INT_MIN/INT_MAX and 64-bit limits in the model's own fields; times a step cannot add to).

Each (FMI version, FMU) runs in a child process, preferably against the sanitizer build (ASan +
UBSan, `build_fmu.py --sanitize`): a crash (signal, sanitizer report, non-zero exit) or a broken
invariant is a failure, reported with the sequence that caused it. Invariants checked per call:
the status is an FMI status; an error status comes with a logged error message; a call returns
within CALL_LIMIT s (the FMUs bound their work per call); after an OK exitInitializationMode or doStep,
every Real variable is finite; a doStep whose end overflows (or rounds back to its start) is not OK; after an OK
restore of a crafted state no Integer output reads INT_MIN.

    python tests/fuzz/fmi_fuzz.py --sequences 100000 --seed 1            # long run, both versions
    python tests/fuzz/fmi_fuzz.py --fmu VSJPlant --fmi-version 3 --only 4711 --seed 1   # replay one

Without --fmu-dir the FMUs are built (sanitized unless --no-sanitize) into the per-user cache.
Sequence i of (seed, version, FMU) is reproducible alone: its random generator is seeded from all four."""
from __future__ import annotations

import argparse
import collections
import json
import math
import os
import random
import struct
import subprocess
import sys
import time
from ctypes import Structure, byref, c_double, c_int, c_size_t, c_uint8, c_void_p, create_string_buffer
from dataclasses import dataclass, field
from pathlib import Path

NAMES = ["VSJPlant", "VSJSignal", "VSJStiffnessController"]
CALL_LIMIT = 60.0  # s per FMI call, generous for the sanitizer build (caps: ~1-2 s in the release build)

# ---------------------------------------------------------------- the serialized state (fmu_core.c)
# SerialHeader: magic, format, size, model[48], fingerprint[72] (64 hex digits), checksum (FNV-1a of the
# Snapshot bytes).
HEADER = struct.Struct("<IIQ48s72sQ")
CHECKSUM_AT = HEADER.size - 8


def fnv1a(data: bytes) -> int:
    h = 14695981039346656037
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(data: bytes | bytearray) -> bytes:
    """`data` with its checksum recomputed over the Snapshot bytes, as a crafted state would carry."""
    out = bytearray(data)
    out[CHECKSUM_AT:HEADER.size] = struct.pack("<Q", fnv1a(bytes(out[HEADER.size:])))
    return bytes(out)


def snapshot_offsets(md) -> dict[str, int]:  # noqa: ANN001 - fmpy ModelDescription
    """Byte offsets (from the start of the serialized bytes) of the Snapshot's fields: the core's
    ('time', 'state', ...), each variable ('v.<name>', model.toml order: double for Real, int
    otherwise) and the model's internal struct ('x', 8-byte aligned)."""
    variables = [v for v in md.modelVariables if v.causality != "independent"]
    ctype = {"Real": c_double, "Float64": c_double}

    class V(Structure):
        _fields_ = [(f"f{i}", ctype.get(v.type, c_int)) for i, v in enumerate(variables)]

    class S(Structure):
        _fields_ = [("time", c_double), ("start_time", c_double), ("stop_time", c_double),
                    ("stop_time_defined", c_int), ("state", c_int), ("outputs_valid", c_int), ("v", V),
                    ("x", c_double)]

    out = {name: HEADER.size + getattr(S, name).offset for name, _ in S._fields_}
    for i, v in enumerate(variables):
        out[f"v.{v.name}"] = out["v"] + getattr(V, f"f{i}").offset
    return out


# ---------------------------------------------------------------- interesting values
REALS = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-3, 3.0, 7.0, 100.0, 1e6, -1e6, 1e12, 1e15, -1e15, 1e300, -1e300,
         1.7976931348623157e308, -1.7976931348623157e308, 5e-324, 2.2250738585072014e-308, math.nan, math.inf,
         -math.inf, math.pi / 2, 2 * math.pi, 100 * math.pi, 2.356194490192345]
INTS = [0, 1, -1, 2, 3, 4, 5, 7, 16, 17, 100, 255, 2 ** 31 - 1, -2 ** 31, 10 ** 9, -10 ** 9]
STEPS = [1e-3, 1e-3, 1e-3, 1e-2, 0.1, 1.0, 1e-6, 1e-9, 1e-12, 5e-16, 1e-300, 5e-324, 0.0, -1e-3, math.nan,
         math.inf, 10.0, 100.0, 1e3, 1e4, 1e6, 1e30, 1e308]
STATE_INTS = [0, 1, 2, 3, 4, 5, 6, 8, 11, 12, 16, 17, 32, 64, 100, 1000, -1, -2, -1000, 2 ** 31 - 1, -2 ** 31]
# The integer limits a restored state may carry in any int / long field of the model's struct (issue 25: abs(INT_MIN)
# let crank_stop = INT_MIN through): 32-bit at every 4-byte slot, 64-bit at every 8-byte slot.
INT32_LIMITS = [-2 ** 31, -2 ** 31, 2 ** 31 - 1, -2 ** 31 + 1]  # INT_MIN twice: abs() of it is the classic
INT64_LIMITS = [-2 ** 63, 2 ** 63 - 1, 2 ** 62, -2 ** 31, 2 ** 31]
# Times and steps whose sum overflows to +-inf or rounds back to the start (a doStep that must not return OK).
HUGE = [1.7976931348623157e308, 1e308, -1.7976931348623157e308, -1e308, 9e307]


def real(rng: random.Random, lo: float | None = None, hi: float | None = None, sane: float = 0.0) -> float:
    """An extreme value mostly; with probability `sane` an ordinary one (within [lo, hi] if given)."""
    if rng.random() < sane:
        if lo is not None and hi is not None:
            return rng.uniform(lo, hi)
        return rng.gauss(0.0, 1.0) * 10 ** rng.uniform(-3, 3)
    if lo is not None and hi is not None and rng.random() < 0.4:
        return rng.choice([lo, hi, rng.uniform(lo, hi), lo - abs(lo) * 1e-12 - 1e-300, hi * (1 + 1e-12) + 1e-300])
    return rng.choice(REALS) if rng.random() < 0.8 else rng.uniform(-1, 1) * 10 ** rng.uniform(-20, 20)


def wrap(value: int, bits: int, signed: bool = True) -> int:
    value &= (1 << bits) - 1
    return value - (1 << bits) if signed and value >= 1 << (bits - 1) else value


# ---------------------------------------------------------------- one instance, either FMI version
@dataclass
class Outcome:
    status: int
    seconds: float
    logged_error: bool


class Instance:
    """One co-simulation instance driven by raw FMI calls; every call returns an Outcome."""

    def __init__(self, unzipdir: str, md, version: int, name: str, guid: str | None = None,  # noqa: ANN001
                 logging_on: bool = False) -> None:
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free
        from fmpy.fmi3 import FMU3Slave
        self.version, self.md, self.errors = version, md, 0
        self.time = 0.0
        args = dict(guid=guid or md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        if version == 2:
            self.fmu = FMU2Slave(**args)

            def logger2(_env, _name, status, _cat, _msg):  # noqa: ANN001 - ctypes callback
                self.errors += status >= 3

            self._logger = fmi2CallbackLoggerTYPE(logger2)
            self._callbacks = fmi2CallbackFunctions(logger=self._logger,
                                                    allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                                                    freeMemory=fmi2CallbackFreeMemoryTYPE(free))
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        else:
            self.fmu = FMU3Slave(**args)

            def logger3(_env, status, _cat, _msg):  # noqa: ANN001 - ctypes callback
                self.errors += status >= 3

            self.fmu.instantiate(logMessage=logger3, loggingOn=logging_on)

    def call(self, fn, *args) -> Outcome:  # noqa: ANN001
        from fmpy.fmi1 import FMICallException
        before, t0 = self.errors, time.perf_counter()
        try:
            fn(*args)
            status = 0
        except FMICallException as exc:
            status = exc.status
        except AttributeError:  # fmpy decoding a String value the FMU (rightly) left untouched
            status = 0
        return Outcome(status, time.perf_counter() - t0, self.errors > before)

    def raw(self, name: str, *args) -> Outcome:
        return self.call(getattr(self.fmu, name), self.fmu.component, *args)

    def free(self) -> None:
        self.fmu.freeInstance()


# ---------------------------------------------------------------- one sequence
class Violation(Exception):
    pass


STATS: collections.Counter[str] = collections.Counter()  # "<call> ok" / "<call> refused", per child


@dataclass
class Pools:
    """What a sequence may hand to the target: other models' states and serialized bytes."""
    foreign_states: list = field(default_factory=list)
    foreign_bytes: list[bytes] = field(default_factory=list)


class Sequence:
    def __init__(self, rng: random.Random, unzipdir: str, md, version: int, pools: Pools) -> None:  # noqa: ANN001
        self.rng, self.unzipdir, self.md, self.version, self.pools = rng, unzipdir, md, version, pools
        self.variables = [v for v in md.modelVariables if v.causality != "independent"]
        self.reals = [v.valueReference for v in self.variables if v.type in ("Real", "Float64")]
        self.offsets = snapshot_offsets(md)
        self.int_fields = {"stop_time_defined", "state", "outputs_valid"} | {
            f"v.{v.name}" for v in self.variables if v.type not in ("Real", "Float64")}
        self.inst: Instance | None = None
        self.states: list = []
        self.blobs: list[bytes] = []
        self.log: list[str] = []
        self.broken = False  # the last call failed: the instance is (most likely) in the error state
        self.limit_crafted = False  # the last crafted state carries an integer limit (with_integer_limit)

    # -- checks
    def check(self, what: str, out: Outcome) -> Outcome:
        self.log.append(f"{what} -> {out.status}")
        self.broken = out.status >= 3
        STATS[f"{what.split('(')[0].split(' ')[0]} {'ok' if out.status <= 1 else 'refused'}"] += 1
        if out.status not in range(5):
            raise Violation(f"{what}: status {out.status} is not an FMI status")
        if out.status >= 3 and not out.logged_error:
            raise Violation(f"{what}: status {out.status} without a logged error message")
        if out.seconds > CALL_LIMIT:
            raise Violation(f"{what}: took {out.seconds:.1f} s (> {CALL_LIMIT} s): unbounded work")
        return out

    def check_finite(self, what: str) -> None:
        inst = self.inst
        getter = inst.fmu.getReal if self.version == 2 else inst.fmu.getFloat64
        values: list[float] = []
        out = self.check(f"get all Reals after {what}", inst.call(lambda: values.extend(getter(self.reals))))
        if out.status >= 3:
            raise Violation(f"get after an OK {what} failed")
        bad = [v.name for v, x in zip([v for v in self.variables if v.valueReference in self.reals], values)
               if not math.isfinite(x)]
        if bad:
            raise Violation(f"{what} returned OK with non-finite {bad}")

    def check_integers(self, what: str) -> None:
        """No Integer output or local reads INT_MIN after an OK call: none of ours counts or enumerates down to it, and
        it is what a restored INT_MIN passed on unchecked reads as (theta_R_stop = -2147483648 with OK, issue 25)."""
        inst = self.inst
        # FMI 2.0: Integer and Enumeration through fmi2GetInteger; FMI 3.0: Int32 and Enumeration (Int64)
        groups = {"Integer": ("Integer", "Enumeration")} if self.version == 2 else {
            "Int32": ("Int32",), "Int64": ("Enumeration",)}
        for kind, types in groups.items():
            refs = [v for v in self.variables if v.type in types and v.causality in ("output", "local")]
            if not refs:
                continue
            values: list[int] = []
            getter = getattr(inst.fmu, f"get{kind}")
            out = inst.call(lambda: values.extend(getter([v.valueReference for v in refs])))
            if out.status >= 3:
                continue  # a state the FMU refuses to report from is not this invariant's to judge
            bad = [f"{v.name} = {x}" for v, x in zip(refs, values) if x == -2 ** 31]
            if bad:
                raise Violation(f"{what} returned OK and then {bad}: an integer limit passed on unchecked")

    # -- operations
    def op_instantiate(self) -> None:
        rng = self.rng
        if self.inst is not None:
            self.op_free()
        guid = None if rng.random() < 0.95 else "{00000000-0000-0000-0000-000000000000}"
        try:
            self.inst = Instance(self.unzipdir, self.md, self.version, rng.choice(["a", "inst", "x" * 300]), guid,
                                 logging_on=rng.random() < 0.2)
            self.log.append("instantiate")
        except Exception as exc:  # fmpy raises a plain Exception when instantiation returns NULL
            if guid is None:
                raise Violation(f"instantiate with the right GUID failed: {exc}") from None
            self.inst = None
            self.log.append("instantiate (wrong GUID) refused")

    def op_free(self) -> None:
        for s in self.states:
            self.inst.raw("fmi2FreeFMUstate" if self.version == 2 else "fmi3FreeFMUState", byref(s))
        self.states = []
        self.inst.free()
        self.inst = None
        self.log.append("free")

    def op_init(self) -> None:
        rng, inst = self.rng, self.inst
        start = 0.0 if rng.random() < 0.6 else real(rng)
        stop = None if rng.random() < 0.6 else (start + abs(real(rng)) if rng.random() < 0.7 else real(rng))
        if self.version == 2:
            self.check("setupExperiment", inst.call(inst.fmu.setupExperiment, None, start, stop))
            self.check("enterInitializationMode", inst.raw("fmi2EnterInitializationMode"))
        else:
            self.check("enterInitializationMode", inst.call(inst.fmu.enterInitializationMode, None, start, stop))
        inst.time = start if math.isfinite(start) else 0.0

    def op_exit(self) -> None:
        name = "fmi2ExitInitializationMode" if self.version == 2 else "fmi3ExitInitializationMode"
        if self.check("exitInitializationMode", self.inst.raw(name)).status <= 1:
            self.check_finite("exitInitializationMode")

    def random_vrs(self) -> list[int]:
        rng = self.rng
        n = rng.choice([0, 1, 1, 1, 2, 3])
        pool = [v.valueReference for v in self.variables]
        return [rng.choice(pool) if rng.random() < 0.9 else rng.choice([len(pool), 2 ** 32 - 1, 99999])
                for _ in range(n)]

    def kinds(self) -> list[str]:
        if self.version == 2:
            return ["Real", "Integer", "Boolean", "String"]
        return ["Float64", "Int32", "Int64", "Boolean", "Float32", "UInt8", "UInt64", "String"]

    def value_for(self, kind: str, vr: int) -> object:
        rng = self.rng
        var = next((v for v in self.variables if v.valueReference == vr), None)
        lo = float(var.min) if var is not None and var.min is not None else None
        hi = float(var.max) if var is not None and var.max is not None else None
        if kind in ("Real", "Float64", "Float32"):
            return real(rng, lo, hi, sane=0.5)
        if kind == "Boolean":
            return rng.choice([0, 1, 1, 2]) if self.version == 2 else rng.random() < 0.5
        if kind == "String":
            return rng.choice(["", "x", "1.0"])
        bits = {"UInt8": 8, "Int32": 32, "Integer": 32}.get(kind, 64)
        # 64-bit setters (FMI 3.0 Int64 reaches the Enumerations) get the 64-bit limits too (issue 25, round 3):
        # an INT64_MIN through fmi3SetInt64 must be refused as out of range, not truncated into an int
        pool = INTS + INT64_LIMITS if bits == 64 else INTS
        value = rng.choice(pool) if rng.random() < 0.7 or lo is None else int(rng.uniform(lo - 2, hi + 2))
        return wrap(value, bits, signed=not kind.startswith("U"))

    def settable(self, kind: str) -> list[int]:
        """Inputs and parameters that `kind`'s setter reaches."""
        reach = {"Real": ("Real",), "Float64": ("Float64",), "Integer": ("Integer", "Enumeration"),
                 "Int32": ("Int32",), "Int64": ("Enumeration",), "Boolean": ("Boolean",)}.get(kind, ())
        return [v.valueReference for v in self.variables
                if v.type in reach and v.causality in ("input", "parameter")]

    def op_set(self) -> None:
        rng, inst = self.rng, self.inst
        kind = rng.choice(self.kinds()[:3] * 3 + self.kinds())
        legal = self.settable(kind)
        vrs = rng.sample(legal, min(len(legal), rng.choice([1, 1, 2, 4]))) if legal and rng.random() < 0.6 \
            else self.random_vrs()
        values = [self.value_for(kind, vr) for vr in vrs]
        self.check(f"set{kind} {vrs}={values}", inst.call(getattr(inst.fmu, f"set{kind}"), vrs, values))

    def op_get(self) -> None:
        rng, inst = self.rng, self.inst
        kind = rng.choice(self.kinds())
        vrs = self.random_vrs()
        if self.version == 3 and rng.random() < 0.1:
            self.check(f"get{kind} nValues", inst.call(getattr(inst.fmu, f"get{kind}"), vrs, len(vrs) + 1))
        else:
            self.check(f"get{kind} {vrs}", inst.call(getattr(inst.fmu, f"get{kind}"), vrs))

    def op_step(self) -> None:
        rng, inst = self.rng, self.inst
        h = rng.choice(STEPS) if rng.random() < 0.5 else 10 ** rng.uniform(-8, 1)
        t = inst.time if rng.random() < 0.9 else real(rng)
        if rng.random() < 0.05:  # a step whose end overflows (or, from a huge time, rounds back to its start)
            t, h = (rng.choice(HUGE) if rng.random() < 0.7 else t), rng.choice([1e308, 1.7976931348623157e308, 1.0])
        out = self.check(f"doStep({t!r}, {h!r})", inst.call(inst.fmu.doStep, t, h))
        if out.status <= 1:
            if not math.isfinite(t + h) or (h > 0 and t + h == t):
                raise Violation(f"doStep({t!r}, {h!r}) returned OK although its end {t + h!r} overflows or rounds "
                                "to its start")
            inst.time = t + h
            self.check_finite("doStep")
            self.check_integers("doStep")

    def op_get_state(self) -> None:
        rng, inst = self.rng, self.inst
        fn = "fmi2GetFMUstate" if self.version == 2 else "fmi3GetFMUState"
        if self.states and rng.random() < 0.3:  # into an existing state
            self.check("getFMUstate (reuse)", inst.raw(fn, byref(rng.choice(self.states))))
        elif self.pools.foreign_states and rng.random() < 0.15:  # into another model's state
            target = c_void_p(rng.choice(self.pools.foreign_states).value)
            if self.check("getFMUstate into a foreign state", inst.raw(fn, byref(target))).status <= 1:
                raise Violation("getFMUstate wrote into another model's state")
        else:
            state = c_void_p()
            if self.check("getFMUstate", inst.raw(fn, byref(state))).status <= 1 and len(self.states) < 8:
                self.states.append(state)

    def op_set_state(self) -> None:
        rng, inst = self.rng, self.inst
        fn = "fmi2SetFMUstate" if self.version == 2 else "fmi3SetFMUState"
        if self.pools.foreign_states and (not self.states or rng.random() < 0.2):
            if self.check("setFMUstate (foreign)", inst.raw(fn, rng.choice(self.pools.foreign_states))).status <= 1:
                raise Violation("setFMUstate accepted another model's state")
        elif self.states:
            self.check("setFMUstate", inst.raw(fn, rng.choice(self.states)))

    def op_serialize(self) -> None:
        if not self.states:
            return
        inst = self.inst
        blob: list[bytes] = []
        fn = inst.fmu.serializeFMUstate if self.version == 2 else inst.fmu.serializeFMUState
        state = self.rng.choice(self.states)
        if self.check("serialize", inst.call(lambda: blob.append(fn(state)))).status <= 1 and len(self.blobs) < 8:
            self.blobs.append(blob[0])

    def crafted(self) -> bytes:
        """A valid serialized state with fields overwritten; the checksum recomputed (mostly)."""
        rng = self.rng
        data = bytearray(rng.choice(self.blobs))
        self.limit_crafted = rng.random() < 0.25 and self.offsets["x"] < len(data) - 8
        if self.limit_crafted:
            return self.with_integer_limit(data)
        for _ in range(rng.choice([1, 1, 2, 3, 6])):
            roll = rng.random()
            if roll < 0.25:  # a field of the core or a variable
                key = rng.choice([k for k in self.offsets if k not in ("v", "x")])
                at = self.offsets[key]
                is_int = key in self.int_fields
            else:  # anywhere in the model's internal struct (or the variables)
                lo = self.offsets["x"] if roll < 0.8 else self.offsets["v"]
                lo = lo if lo < len(data) - 8 else HEADER.size
                at = rng.randrange(lo, len(data) - 8) & ~3
                is_int = rng.random() < 0.5
            if at + 8 > len(data):
                continue
            if is_int:
                data[at:at + 4] = struct.pack("<i", wrap(rng.choice(STATE_INTS), 32))
            elif at % 8 == 0 and at + 8 <= len(data):  # the core's times: also those a step cannot add to
                data[at:at + 8] = struct.pack("<d", rng.choice(HUGE) if key_is_time(self.offsets, at) and
                                              rng.random() < 0.5 else real(rng))
            else:
                data[at] ^= 1 << rng.randrange(8)
        return reseal(data) if rng.random() < 0.9 else bytes(data)

    def with_integer_limit(self, data: bytearray) -> bytes:
        """`data` with one integer limit in the model's struct and nothing else changed (so that only the model's
        own check stands between it and the next doStep), the checksum recomputed."""
        rng, start = self.rng, self.offsets["x"]
        small = small_int_slots(data, start)
        # mostly where a mode, flag or count lives (a small int32 there), else any slot
        at = rng.choice(small) if small and rng.random() < 0.8 else rng.randrange(start, len(data) - 8) & ~3
        if at % 8 == 0 and rng.random() < 0.3:
            data[at:at + 8] = struct.pack("<q", rng.choice(INT64_LIMITS))
        else:
            data[at:at + 4] = struct.pack("<i", rng.choice(INT32_LIMITS))
        return reseal(data)

    def op_deserialize(self) -> None:
        rng, inst = self.rng, self.inst
        self.limit_crafted = False
        if self.blobs and rng.random() < 0.7:
            data = self.crafted() if rng.random() < 0.75 else rng.choice(self.blobs)
        elif self.pools.foreign_bytes and rng.random() < 0.5:
            data = rng.choice(self.pools.foreign_bytes)
        else:
            data = bytes(rng.randrange(256) for _ in range(rng.choice([0, 1, 8, 120, 600, 2000])))
        state = c_void_p()
        fn = inst.fmu.deSerializeFMUstate if self.version == 2 else inst.fmu.deserializeFMUState
        if self.check("deserialize", inst.call(fn, data, state)).status <= 1:
            self.states.append(state)
            if rng.random() < 0.8:  # restore it and step on from there
                out = self.check("setFMUstate (deserialized)",
                                 inst.raw("fmi2SetFMUstate" if self.version == 2 else "fmi3SetFMUState", state))
                inst.time = self.restored_time(data)
                if out.status <= 1:
                    self.check_integers("setFMUstate (deserialized)")
                    if self.limit_crafted:  # an integer limit got through: step on it at once, where it would act
                        h = 1e-3
                        step = self.check(f"doStep({inst.time!r}, {h!r}) after an integer limit",
                                          inst.call(inst.fmu.doStep, inst.time, h))
                        if step.status <= 1:
                            inst.time += h
                            self.check_finite("doStep after an integer limit")
                            self.check_integers("doStep after an integer limit")

    def restored_time(self, data: bytes) -> float:
        """The time a deserialized state carries (so that the next doStep continues from it)."""
        if len(data) < self.offsets["time"] + 8:
            return 0.0
        return struct.unpack_from("<d", data, self.offsets["time"])[0]

    def op_misc(self) -> None:
        rng, inst = self.rng, self.inst
        v2 = self.version == 2
        choice = rng.randrange(6)
        if choice == 0:
            self.check("terminate", inst.raw("fmi2Terminate" if v2 else "fmi3Terminate"))
        elif choice == 1:
            self.check("reset", inst.raw("fmi2Reset" if v2 else "fmi3Reset"))
            inst.time = 0.0
        elif choice == 2:
            cats = rng.sample(["logEvents", "logStatusError", "logSolver", "logCalls", "logNothing"], rng.randrange(3))
            self.check(f"setDebugLogging {cats}", inst.call(inst.fmu.setDebugLogging, rng.random() < 0.5, cats))
        elif choice == 3 and v2:
            from fmpy.fmi2 import fmi2LastSuccessfulTime
            self.check("getRealStatus", inst.call(inst.fmu.getRealStatus, fmi2LastSuccessfulTime))
        elif choice == 4:
            name = rng.choice(["fmi2CancelStep"] if v2 else ["fmi3EnterEventMode", "fmi3EnterStepMode",
                                                             "fmi3EnterConfigurationMode"])
            self.check(name, inst.raw(name))
        elif choice == 5 and self.states:
            size = c_size_t()
            fn = "fmi2SerializedFMUstateSize" if v2 else "fmi3SerializedFMUStateSize"
            self.check("serializedSize", inst.raw(fn, rng.choice(self.states), byref(size)))
            if size.value and rng.random() < 0.5:  # a buffer too short
                buf = create_string_buffer(8) if v2 else (c_uint8 * 8)()
                fn = "fmi2SerializeFMUstate" if v2 else "fmi3SerializeFMUState"
                self.check("serialize short", inst.raw(fn, rng.choice(self.states), buf, 8))

    def run(self, n_calls: int) -> None:
        ops = [(self.op_set, 5), (self.op_get, 3), (self.op_step, 8), (self.op_init, 2), (self.op_exit, 2),
               (self.op_get_state, 2), (self.op_set_state, 2), (self.op_serialize, 2), (self.op_deserialize, 3),
               (self.op_misc, 2), (self.op_instantiate, 0.3)]
        weights = [w for _, w in ops]
        self.op_instantiate()
        # A legal start most of the time, so the deeper states are reached.
        if self.inst is not None and self.rng.random() < 0.8:
            self.op_init()
            self.op_exit()
        for _ in range(n_calls):
            if self.inst is None:
                self.op_instantiate()
                continue
            if self.broken and self.rng.random() < 0.5:  # recover, so the deeper states are reached again
                self.check("reset", self.inst.raw("fmi2Reset" if self.version == 2 else "fmi3Reset"))
                self.inst.time = 0.0
                self.op_init()
                self.op_exit()
                continue
            op = self.rng.choices([o for o, _ in ops], weights)[0]
            op()
        if self.inst is not None:
            self.op_free()


def small_int_slots(data: bytes | bytearray, start: int) -> list[int]:
    """The 4-byte slots from `start` on whose int32 value is a small number (-1..16): in a valid state, where the
    model keeps its modes, flags and counts (a nonzero double's halves are rarely that; a 0.0 gives two such
    slots, which is the price of finding the modes that are 0)."""
    n = (len(data) - start) // 4
    values = struct.unpack_from(f"<{n}i", data, start)
    return [start + 4 * i for i, v in enumerate(values) if -1 <= v <= 16]


def key_is_time(offsets: dict[str, int], at: int) -> bool:
    """Whether byte offset `at` is one of the core's times (time, start_time, stop_time)."""
    return at in (offsets["time"], offsets["start_time"], offsets["stop_time"])


def seeded(seed: int, version: int, name: str, index: int) -> random.Random:
    return random.Random(f"{seed}:{version}:{name}:{index}")


# ---------------------------------------------------------------- the child: sequences in one process
def foreign_pools(dirs: dict[str, str], mds: dict, version: int, target: str) -> tuple[Pools, list]:  # noqa: ANN001
    """Initialized instances of the other models, a state and its bytes of each (kept alive)."""
    pools, keep = Pools(), []
    for name in NAMES:
        if name == target:
            continue
        inst = Instance(dirs[name], mds[name], version, f"foreign_{name}")
        if version == 2:
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
        else:
            inst.fmu.enterInitializationMode(startTime=0.0)
        inst.fmu.exitInitializationMode()
        inst.fmu.doStep(0.0, 1e-3)
        state = c_void_p()
        getattr(inst.fmu, "fmi2GetFMUstate" if version == 2 else "fmi3GetFMUState")(inst.fmu.component, byref(state))
        pools.foreign_states.append(state)
        ser = inst.fmu.serializeFMUstate if version == 2 else inst.fmu.serializeFMUState
        pools.foreign_bytes.append(ser(state))
        keep.append(inst)
    return pools, keep


def child(fmu_dir: Path, version: int, target: str, seed: int, first: int, count: int, calls: int) -> int:
    from fmpy import extract, read_model_description
    import tempfile
    work = Path(tempfile.mkdtemp(prefix="vsj_fuzz_"))
    dirs = {n: extract(str(fmu_dir / f"{n}.fmu"), unzipdir=str(work / n)) for n in NAMES}
    mds = {n: read_model_description(dirs[n]) for n in NAMES}
    pools, _keep = foreign_pools(dirs, mds, version, target)
    for i in range(first, first + count):
        print(f"SEQ {i}", flush=True)
        seq = Sequence(seeded(seed, version, target, i), dirs[target], mds[target], version, pools)
        try:
            seq.run(calls)
            print(f"END {i}", flush=True)
        except Violation as exc:
            print(f"VIOLATION {i}: {exc}\n  last calls: {seq.log[-8:]}", flush=True)
            return 3
    print("STATS " + json.dumps(STATS), flush=True)
    print("DONE", flush=True)
    return 0


# ---------------------------------------------------------------- the parent
@dataclass
class Finding:
    version: int
    fmu: str
    sequence: int
    kind: str  # "crash", "violation", "hang"
    detail: str


@dataclass
class Report:
    sequences: int = 0
    findings: list[Finding] = field(default_factory=list)
    calls: collections.Counter[str] = field(default_factory=collections.Counter)
    seconds: float = 0.0


def sanitizer_env() -> dict[str, str]:
    from vsj_cosim import fmubuild
    env = dict(os.environ)
    cc = fmubuild.find_compiler()
    asan = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    env.update({"LD_PRELOAD": str(Path(asan).resolve()),
                "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1:detect_stack_use_after_return=1",
                "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
    return env


def run_batch(cmd: list[str], env: dict[str, str] | None, seq_timeout: float) -> tuple[str, str, int | None]:
    """Run a child; kill it when no sequence starts or ends for `seq_timeout` s (a hang). Returns its
    stdout, stderr and exit code (None: killed as hung)."""
    import queue
    import tempfile
    import threading
    lines: queue.Queue[str | None] = queue.Queue()
    with tempfile.TemporaryFile(mode="w+") as err:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=err, text=True)

        def pump() -> None:
            for line in proc.stdout:
                lines.put(line)
            lines.put(None)

        threading.Thread(target=pump, daemon=True).start()
        out: list[str] = []
        while True:
            try:
                line = lines.get(timeout=seq_timeout)
            except queue.Empty:
                proc.kill()
                proc.wait()
                err.seek(0)
                return "".join(out), err.read(), None
            if line is None:
                break
            out.append(line)
        rc = proc.wait()
        err.seek(0)
        return "".join(out), err.read(), rc


def fuzz(fmu_dirs: dict[int, Path], names: list[str], seed: int, sequences: int, calls: int = 30,
         env: dict[str, str] | None = None, seq_timeout: float = 300.0, log=print) -> Report:  # noqa: ANN001
    """Run `sequences` sequences per (version in fmu_dirs, FMU in names), each batch in a child process
    (restarted after a crash or a hang, from the next sequence)."""
    report, t0 = Report(), time.perf_counter()
    for version, folder in fmu_dirs.items():
        for name in names:
            first = 0
            while first < sequences:
                cmd = [sys.executable, __file__, "--child", "--fmu-dir", str(folder), "--fmi-version", str(version),
                       "--fmu", name, "--seed", str(seed), "--first", str(first),
                       "--sequences", str(sequences - first), "--calls", str(calls)]
                out, err, rc = run_batch(cmd, env, seq_timeout)
                seqs = [int(line.split()[1]) for line in out.splitlines() if line.startswith("SEQ ")]
                last = seqs[-1] if seqs else first
                for line in out.splitlines():
                    if line.startswith("STATS "):
                        report.calls.update(json.loads(line[6:]))
                if rc == 0 and "DONE" in out:
                    report.sequences += sequences - first
                    break
                report.sequences += last - first + 1
                if rc == 3:
                    kind, detail = "violation", next(ln for ln in out.splitlines() if ln.startswith("VIOLATION"))
                    detail += "\n" + out.split(detail, 1)[1][:1500]
                elif rc is None:
                    kind, detail = "hang", f"sequence {last} made no progress within {seq_timeout} s"
                else:
                    summary = next((ln.strip() for ln in err.splitlines() if "SUMMARY:" in ln or "runtime error" in ln),
                                   err.strip().splitlines()[-1] if err.strip() else "")
                    kind, detail = "crash", f"exit {rc}: {summary}\n{err[-3000:]}"
                report.findings.append(Finding(version, name, last, kind, detail))
                log(f"FMI {version} {name} sequence {last}: {kind}: {detail.splitlines()[0][:300]}")
                first = last + 1
            log(f"FMI {version} {name}: {sequences} sequences, {time.perf_counter() - t0:.0f} s so far")
    report.seconds = time.perf_counter() - t0
    return report


def build(sanitize: bool, versions: list[int]) -> dict[int, Path]:
    from vsj_cosim import fmubuild
    out = {}
    for v in versions:
        fmubuild.build_all(NAMES, sanitize=sanitize, log=lambda _m: None, fmi_version=v)
        out[v] = fmubuild.default_out(sanitize=sanitize, fmi_version=v)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sequences", type=int, default=300, help="sequences per FMU and FMI version")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--calls", type=int, default=30, help="calls per sequence")
    p.add_argument("--fmu", choices=NAMES, action="append", help="FMU(s) to fuzz (default: all three)")
    p.add_argument("--fmi-version", type=int, choices=[2, 3], action="append", help="default: both")
    p.add_argument("--fmu-dir", type=Path, help="folder with prebuilt FMUs (one FMI version)")
    p.add_argument("--no-sanitize", action="store_true", help="fuzz the release build")
    p.add_argument("--only", type=int, help="replay this one sequence")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--first", type=int, default=0, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    versions = a.fmi_version or [2, 3]
    names = a.fmu or NAMES
    if a.child:
        return child(a.fmu_dir, versions[0], names[0], a.seed, a.first, a.sequences, a.calls)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    dirs = {versions[0]: a.fmu_dir} if a.fmu_dir else build(not a.no_sanitize, versions)
    env = None if a.no_sanitize else sanitizer_env()
    if a.only is not None:
        for v, folder in dirs.items():
            for n in names:
                rc = subprocess.run([sys.executable, __file__, "--child", "--fmu-dir", str(folder), "--fmi-version",
                                     str(v), "--fmu", n, "--seed", str(a.seed), "--first", str(a.only),
                                     "--sequences", "1", "--calls", str(a.calls)], env=env).returncode
                print(f"FMI {v} {n} sequence {a.only}: exit {rc}")
        return 0
    report = fuzz(dirs, names, a.seed, a.sequences, a.calls, env)
    print(f"{report.sequences} sequences ({len(dirs)} FMI version(s) x {len(names)} FMU(s), seed {a.seed}, "
          f"{a.calls} calls each) in {report.seconds:.0f} s: {len(report.findings)} finding(s)")
    print("calls: " + ", ".join(f"{k} {v}" for k, v in sorted(report.calls.items())))
    for f in report.findings:
        print(f"  FMI {f.version} {f.fmu} sequence {f.sequence}: {f.kind}: {f.detail.splitlines()[0]}")
    return 1 if report.findings else 0


if __name__ == "__main__":
    sys.exit(main())
