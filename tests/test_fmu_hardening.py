"""Issue 14, defects 6-8: the FMUs bound their work per doStep, never report nonsense with OK, and
check every restored FMU state; each case for the FMI 2.0 and the FMI 3.0 layer. Every test says
what the FMUs did before (each failed then). The fuzzer of call sequences (tests/fuzz/fmi_fuzz.py)
runs at the end, briefly, against the sanitizer build."""
from __future__ import annotations

import math
import struct
import time
from ctypes import byref, c_void_p

import pytest
from fmpy import read_model_description

from fmi3_driver import Slave3, fmi3_fmu
from fmu_helpers import Slave, build_fingerprint, unzip
from fuzz import fmi_fuzz
from test_plant_fmi import expect_error

VERSIONS = [2, 3]


@pytest.fixture(scope="module")
def dirs(plant_dir, controller_dir, signal_dir, tmp_path_factory):
    three = {n: unzip(fmi3_fmu(n), tmp_path_factory.mktemp(f"{n}_3")) for n in fmi_fuzz.NAMES}
    return {2: {"VSJPlant": plant_dir, "VSJStiffnessController": controller_dir, "VSJSignal": signal_dir}, 3: three}


@pytest.fixture
def open_fmu(dirs):
    opened = []

    def make(name: str, version: int):
        s = Slave(dirs[2][name], name) if version == 2 else Slave3(dirs[3][name], name)
        opened.append(s)
        return s

    yield make
    for s in opened:
        s.fmu.freeInstance()


def init(s, start: float = 0.0, **params):  # noqa: ANN001 - Slave or Slave3
    """Start values set in initialization mode (FMI 2.0) or before it (FMI 3.0), then exit it."""
    if isinstance(s, Slave):
        s.initialize(start=start, **params)
    else:
        s.initialize(start, **params)
    return s


def state_fns(version: int) -> tuple[str, str]:
    return ("fmi2GetFMUstate", "fmi2SetFMUstate") if version == 2 else ("fmi3GetFMUState", "fmi3SetFMUState")


def serialized(s, version: int) -> bytes:  # noqa: ANN001
    state = s.fmu.getFMUstate() if version == 2 else s.fmu.getFMUState()
    return s.fmu.serializeFMUstate(state) if version == 2 else s.fmu.serializeFMUState(state)


def deserialize(s, version: int, data: bytes):  # noqa: ANN001
    return s.fmu.deSerializeFMUstate(data) if version == 2 else s.fmu.deserializeFMUState(data)


# ---------------------------------------------------------------- defect 6: bounded work per doStep

@pytest.mark.parametrize("version", VERSIONS)
def test_controller_refuses_a_step_beyond_its_sample_cap(open_fmu, version):
    """Before: doStep(0, 1e4) at Ts = 1 ms ran 1e7 sample instants (5-10 s) and returned OK; 1e6 s
    took about 16 min. Now a step needing more than 1e6 instants is refused at once, naming the cap
    and the longest step that stays under it; 1000 s steps (1e6 instants) still run."""
    c = init(open_fmu("VSJStiffnessController", version))
    t0 = time.perf_counter()
    expect_error(c, lambda: c.fmu.doStep(0.0, 1e4), "more than the cap of 1000000 per doStep: use communication "
                                                   "steps of at most 1000 s")
    assert time.perf_counter() - t0 < 0.5
    c2 = init(open_fmu("VSJStiffnessController", version))
    c2.fmu.doStep(0.0, 999.0)
    assert math.isfinite(c2.get("tau_R"))


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("h", [1e5, 1e30])
def test_signal_refuses_a_step_beyond_its_sample_cap(open_fmu, version, h):
    """Before: random mode sampled (t - startTime) / Ts samples in one call without a cap (1e5 s at
    Ts = 1 ms: 1e8 samples), and for h = 1e30 converted 1e33 to a long long (undefined behaviour)
    and returned OK. Now more than 1e7 samples per doStep is an error, at once."""
    s = init(open_fmu("VSJSignal", version), mode=4)
    t0 = time.perf_counter()
    expect_error(s, lambda: s.fmu.doStep(0.0, h), "more than the cap of 10000000 samples per doStep")
    assert time.perf_counter() - t0 < 0.5 and "at most 10000 s" in s.errors()[-1]


@pytest.mark.slow  # a million integrator steps before the cap (5-10 s per version)
@pytest.mark.parametrize("version", VERSIONS)
def test_plant_caps_integrator_steps_per_do_step(open_fmu, version):
    """An undamped joint oscillating for 1e4 s at tolerance 1e-12 needs millions of integrator steps.
    Before: the integrator's own limit (1e6 steps per call, restarted at every event) reported
    "integrator failed ... (too many steps)" without saying what to do. Now the cap counts over the
    whole doStep and the message names it and how to stay under it."""
    p = init(open_fmu("VSJPlant", version), phi_1_start=0.05, motor__d=0.0, module__d=0.0, load__d=0.0,
             solver__tolerance=1e-12)
    expect_error(p, lambda: p.fmu.doStep(0.0, 1e4),
                 "more than 1000000 integrator steps in one communication step (the cap of work per doStep)")
    assert "use shorter communication steps" in p.errors()[-1]


# ---------------------------------------------------------------- defect 7: no nonsense with OK

@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("tau_L, reason", [(1e12, "|psi| must stay below pi/2"),
                                           (3e4, "beyond the deflection stop range")])
def test_plant_refuses_psi_beyond_the_stop_range(open_fmu, version, tau_L, reason):
    """Before: tau_L = 1e12 drove psi through the elastic stop to 9.3e6 rad (the spring law is
    periodic in psi) with every step OK. Now a step ending with |psi| >= pi/2, or beyond
    stop.psi_max + 0.1 rad (3e4 N.m presses 0.3 rad into the default stop), fails with the reason;
    the steps before it stay within that range."""
    p = init(open_fmu("VSJPlant", version), tau_L=tau_L)
    limit = p.get("stop.psi_max") + 0.1
    for k in range(200):
        try:
            p.fmu.doStep(k * 1e-3, 1e-3)
        except Exception:  # noqa: BLE001 - the expected refusal, checked below
            break
        assert abs(p.get("psi")) <= limit
    else:
        pytest.fail(f"200 steps at tau_L = {tau_L} N.m were all OK")
    assert any(reason in m for m in p.errors()), p.errors()


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("psi0, reason", [(3.0, "must stay below pi/2"), (0.3, "beyond the deflection stop range")])
def test_plant_refuses_an_initial_psi_out_of_range(open_fmu, version, psi0, reason):
    """Before: phi_1_start - phi_2_start = 3 rad initialized with OK (a deflection past pi/2, where
    the spring bar's stiffness is negative). Now it is a cross-parameter error."""
    p = open_fmu("VSJPlant", version)
    expect_error(p, lambda: init(p, phi_1_start=psi0), reason)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("psi", [2 * math.pi, 100 * math.pi, math.pi / 2, -math.pi / 2, -2 * math.pi])
def test_controller_refuses_psi_past_half_pi(open_fmu, version, psi):
    """Before: the check was cos(psi) > 0, so psi = 2 pi or 100 pi was taken for psi = 0 and the
    controller ran on with OK. Now |psi| >= pi/2 is an error with the reason, at initialization and
    at a sample instant."""
    c = open_fmu("VSJStiffnessController", version)
    expect_error(c, lambda: init(c, psi=psi), "is not in (-pi/2, pi/2)")
    c2 = init(open_fmu("VSJStiffnessController", version))
    c2.fmu.doStep(0.0, 1e-3)
    c2.set(psi=psi)
    expect_error(c2, lambda: c2.fmu.doStep(1e-3, 1e-3), "is not in (-pi/2, pi/2)")


@pytest.mark.parametrize("version", VERSIONS)
def test_signal_never_returns_nan_with_ok(open_fmu, version):
    """Before: mode sine with startTime = -1e308 gave y = sin(-inf) = NaN with OK. Now a non-finite
    output is an error naming the variable (a check in the shared core after initialization and
    every step, for every FMU); the other modes at that start time stay finite and OK."""
    s = open_fmu("VSJSignal", version)
    expect_error(s, lambda: init(s, start=-1e308, mode=3), "y = NaN is not finite")
    for mode in (1, 2, 4):
        s2 = init(open_fmu("VSJSignal", version), start=-1e308, mode=mode)
        assert math.isfinite(s2.get("y"))
        if mode != 4:  # a step that moves the time (1 s rounds to nothing at -1e308); random mode's sample cap
            s2.fmu.doStep(-1e308, 1e300)  # refuses any such step (test_signal_refuses_a_step_beyond_its_sample_cap)
            assert math.isfinite(s2.get("y"))


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("start, h", [(1e308, 1e308), (1e308, 1.0)])
def test_a_step_whose_end_overflows_or_rounds_to_its_start_is_refused(open_fmu, version, start, h):
    """Issue 25's probe: doStep(1e308, 1e308) returned OK with the FMU time +inf. A step must reach a finite
    later time (t + h overflows to inf, or rounds back to t when h is below t's last digit)."""
    s = init(open_fmu("VSJSignal", version), start=start, mode=1)
    expect_error(s, lambda: s.fmu.doStep(start, h), "does not reach a finite later time")


# ---------------------------------------------------------------- defect 8: FMU states and initialization

@pytest.mark.parametrize("version", VERSIONS)
def test_serialized_state_names_model_and_fmi_version(dirs, open_fmu, version):
    """Before: the header held a magic, the size and the GUID, not the model's name. Now it also
    names the model (and keeps the FMI version's magic and the checksum); format 4 carries the build's
    fingerprint where format 3 had the GUID (tests/test_state_fingerprint.py)."""
    s = init(open_fmu("VSJSignal", version))
    magic, fmt, size, model, fingerprint, _ = fmi_fuzz.HEADER.unpack_from(serialized(s, version))
    assert struct.pack("<I", magic) == f"VSJ{version}".encode() and fmt == 4
    assert model.rstrip(b"\0") == b"VSJSignal"
    assert fingerprint.rstrip(b"\0").decode() == build_fingerprint(dirs[version]["VSJSignal"])
    assert size == len(serialized(s, version)) - fmi_fuzz.HEADER.size


def crafted(s, version: int, field: str, fmt: str, value: float | int) -> bytes:  # noqa: ANN001
    data = bytearray(serialized(s, version))
    struct.pack_into(fmt, data, fmi_fuzz.snapshot_offsets(s.md)[field], value)
    return fmi_fuzz.reseal(data)


@pytest.mark.parametrize("version", VERSIONS)
def test_crafted_plant_state_cannot_overflow_the_integrator(open_fmu, version):
    """Before: a state with the integrator's size ode.n = 1000 (checksum recomputed) was accepted,
    and the next doStep overflowed ode.c's stack buffers (16 states). Now deserialization refuses it
    with the reason."""
    p = init(open_fmu("VSJPlant", version), tau_M=0.5, tau_L=2.0)
    p.fmu.doStep(0.0, 1e-3)
    offsets = fmi_fuzz.snapshot_offsets(p.md)
    # ode.n, ode.n_events: the electrical drive (the default) integrates all 16 states (VSJPlant/model.h)
    assert struct.unpack_from("<ii", serialized(p, version), offsets["x"]) == (16, 5)
    data = crafted(p, version, "x", "<i", 1000)
    expect_error(p, lambda: deserialize(p, version, data), "integrator size 1000 states")


# The tail of VSJPlant's ModelInternal (model.h), the last member of the Snapshot: ... long sensor_n;
# Motion crank_mode; Side crank_stop, gear, psi_contact; DriveBranch drive_branch; (4 bytes padding)
# long n_events. Offsets from the end of the serialized bytes (LP64: long is 8 bytes).
PLANT_TAIL = {"sensor_n": (-40, "<q"), "crank_mode": (-32, "<i"), "crank_stop": (-28, "<i"), "gear": (-24, "<i"),
              "psi_contact": (-20, "<i"), "drive_branch": (-16, "<i"), "n_events": (-8, "<q")}
INT_MIN, INT_MAX, LONG_MAX = -2 ** 31, 2 ** 31 - 1, 2 ** 63 - 1


def plant_tail(data: bytes, name: str) -> int:
    at, fmt = PLANT_TAIL[name]
    return struct.unpack_from(fmt, data, len(data) + at)[0]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name, value, reason", [
    ("crank_stop", INT_MIN, "hybrid mode out of its enumeration"),
    ("crank_mode", INT_MIN, "hybrid mode out of its enumeration"),
    ("gear", INT_MIN, "hybrid mode out of its enumeration"),
    ("psi_contact", INT_MIN, "hybrid mode out of its enumeration"),
    ("crank_stop", INT_MAX, "hybrid mode out of its enumeration"),
    ("drive_branch", INT_MIN, "hybrid mode out of its enumeration"),
    ("sensor_n", LONG_MAX, "counters out of range"),
    ("n_events", LONG_MAX, "counters out of range")])
def test_crafted_plant_state_with_integer_limits_is_refused(open_fmu, version, name, value, reason):
    """Issue 25: before, the plant's check took abs() of its hybrid modes, and abs(INT_MIN) is INT_MIN
    (undefined behaviour; UBSan flags it), so a state with crank_stop = INT_MIN was accepted and the FMU
    reported theta_R_stop = -2147483648 with OK; a sensor counter at LONG_MAX overflowed on the next
    doStep (sensor_n++). Every restored integer is now checked by range."""
    p = init(open_fmu("VSJPlant", version), theta_R_start=math.radians(190))  # at the upper stop: crank_stop = +1
    p.fmu.doStep(0.0, 1e-3)
    data = bytearray(serialized(p, version))
    # the offsets are those of model.h: the state at the upper stop, no deflection contact, one sample taken
    assert (plant_tail(data, "crank_stop"), plant_tail(data, "psi_contact"), plant_tail(data, "sensor_n")) == (1, 0, 2)
    at, fmt = PLANT_TAIL[name]
    struct.pack_into(fmt, data, len(data) + at, value)
    expect_error(p, lambda: deserialize(p, version, fmi_fuzz.reseal(data)), reason)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_count_beyond_int_max_is_reported_saturated(open_fmu, version):
    """Found by the fuzzer (issue 25, INT_MIN in restored states): a restored event count of 2^31 (a valid long)
    was reported through the Integer solver.nEvents cast, as -2147483648 with OK. Counts are now reported
    saturated at INT_MAX."""
    p = init(open_fmu("VSJPlant", version), tau_M=0.5, tau_L=2.0)
    p.fmu.doStep(0.0, 1e-3)
    data = bytearray(serialized(p, version))
    at, fmt = PLANT_TAIL["n_events"]
    struct.pack_into(fmt, data, len(data) + at, INT_MAX + 1)
    state = deserialize(p, version, fmi_fuzz.reseal(data))
    if version == 2:
        p.fmu.setFMUstate(state)
    else:
        p.fmu.setFMUState(state)
    p.fmu.doStep(1e-3, 1e-3)
    vr = next(v.valueReference for v in p.md.modelVariables if v.name == "solver.nEvents")
    got = p.fmu.getInteger([vr])[0] if version == 2 else p.fmu.getInt32([vr])[0]
    assert got == INT_MAX


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("field, fmt, value, reason", [
    ("v.Ts", "<d", 0.0, "Ts = 0 is outside"),
    ("x", "<d", 0.0, "geometry does not match"),
    ("state", "<i", 3, "is not a state"),
    ("time", "<d", math.nan, "times are not finite")])
def test_crafted_controller_state_is_refused(open_fmu, version, field, fmt, value, reason):
    """Before: a state with Ts = 0 (checksum recomputed) was accepted, and the next doStep looped
    forever (t0 + k Ts never reaches the step's end). Every field is now range-checked on
    deserialization: the variables against their [min, max], the core's fields, the model's own."""
    c = init(open_fmu("VSJStiffnessController", version))
    c.fmu.doStep(0.0, 1e-2)
    data = crafted(c, version, field, fmt, value)
    expect_error(c, lambda: deserialize(c, version, data), reason)


@pytest.mark.parametrize("version", VERSIONS)
def test_another_models_state_is_refused(open_fmu, version):
    """Before: fmi2SetFMUstate copied sizeof(its Snapshot) bytes from whatever state it was given, so
    the plant reading the (smaller) signal's state overflowed the heap, and GetFMUstate into another
    model's state wrote past it. States now carry a header with the model's name, its build's
    fingerprint and the size."""
    get, put = state_fns(version)
    p = init(open_fmu("VSJPlant", version))
    s = init(open_fmu("VSJSignal", version))
    signal_state, plant_state = c_void_p(), c_void_p()
    getattr(s.fmu, get)(s.fmu.component, byref(signal_state))
    getattr(p.fmu, get)(p.fmu.component, byref(plant_state))
    expect_error(p, lambda: getattr(p.fmu, put)(p.fmu.component, signal_state), "belongs to another model")
    expect_error(s, lambda: getattr(s.fmu, put)(s.fmu.component, plant_state), "belongs to another model")
    s2 = init(open_fmu("VSJSignal", version))
    expect_error(s2, lambda: getattr(s2.fmu, get)(s2.fmu.component, byref(plant_state)), "belongs to another model")


@pytest.mark.parametrize("version", VERSIONS)
def test_failed_cross_parameter_check_enters_the_error_state(open_fmu, version):
    """Before: a failed cross-parameter check in exitInitializationMode returned an error but left the
    instance in initialization mode, so fixing the parameter and calling it again succeeded. Now the
    instance is in the error state (FMI: only reset, free and state queries are left)."""
    p = open_fmu("VSJPlant", version)
    expect_error(p, lambda: init(p, theta_R_start=math.radians(100)), "theta_R_start must lie within")
    expect_error(p, lambda: p.set(theta_R_start=math.radians(135)), "illegal call in the current state")
    name = "fmi2ExitInitializationMode" if version == 2 else "fmi3ExitInitializationMode"
    expect_error(p, lambda: getattr(p.fmu, name)(p.fmu.component), "illegal call")


# ---------------------------------------------------------------- the fuzzer

def test_fuzzer_helpers_match_the_fmu(dirs):
    """The fuzzer's view of a serialized state: the offsets of the core's fields and of the variables."""
    md = read_model_description(dirs[2]["VSJSignal"])
    s = init(Slave(dirs[2]["VSJSignal"]), start=0.25, mode=3)
    try:
        data = serialized(s, 2)
    finally:
        s.fmu.freeInstance()
    off = fmi_fuzz.snapshot_offsets(md)
    assert struct.unpack_from("<d", data, off["start_time"])[0] == 0.25
    assert struct.unpack_from("<i", data, off["v.mode"])[0] == 3
    assert struct.unpack_from("<d", data, off["v.Ts"])[0] == 1e-3
    assert fmi_fuzz.reseal(data) == data


@pytest.mark.parametrize("code, rc", [("import os; print('SEQ 0', flush=True); os.abort()", -6),
                                      ("import time; print('SEQ 0', flush=True); time.sleep(60)", None),
                                      ("print('SEQ 0'); print('DONE')", 0)])
@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_fuzzer_counts_a_crash_or_a_hang_of_the_child(code, rc):
    """The watchdog and the crash plumbing the fuzzer's verdict rests on: a child killed by a signal
    returns its negative exit code, one without progress for seq_timeout is killed (None)."""
    import sys
    t0 = time.perf_counter()
    out, _err, got = fmi_fuzz.run_batch([sys.executable, "-c", code], None, seq_timeout=2.0)
    assert got == rc and out.startswith("SEQ 0") and time.perf_counter() - t0 < 30


@pytest.mark.slow
def test_fuzzer_finds_nothing_under_the_sanitizers(tmp_path):
    """200 seeded sequences of 30 calls per FMU and FMI version against the ASan + UBSan build; a
    crash, a sanitizer report, a hang or a broken invariant fails (the harness's own test that the
    sanitizers catch a bug is in test_sanitizers.py). Long runs: docs/reliability.md."""
    from test_sanitizers import sanitizer_runtime
    if any(sanitizer_runtime(n) is None for n in ("libasan.so", "libubsan.so")):
        pytest.skip("sanitizer runtime not found by the C compiler")
    dirs = fmi_fuzz.build(sanitize=True, versions=[2, 3])
    report = fmi_fuzz.fuzz(dirs, fmi_fuzz.NAMES, seed=14, sequences=200, env=fmi_fuzz.sanitizer_env(), seq_timeout=120,
                           log=lambda _m: None)
    assert report.sequences == 2 * 3 * 200
    assert report.findings == [], "\n".join(f"{f.version} {f.fmu} {f.sequence} {f.kind}: {f.detail}"
                                            for f in report.findings)
    assert report.calls["doStep ok"] > 1000 and report.calls["deserialize ok"] > 50


def test_fuzzer_puts_integer_limits_where_the_modes_live(open_fmu):
    """The fuzzer's integer-limit states (issue 25): the slots it prefers include the plant's hybrid modes (model.h's
    tail, PLANT_TAIL), and such a state differs from the valid one in that one slot only (so that only the model's
    own check stands in its way; with the abs() check it found theta_R_stop = INT_MIN after a doStep within a few
    hundred sequences)."""
    import random  # noqa: PLC0415

    p = init(open_fmu("VSJPlant", 2))
    p.fmu.doStep(0.0, 1e-3)
    data = serialized(p, 2)
    seq = fmi_fuzz.Sequence(random.Random(1), "", p.md, 2, fmi_fuzz.Pools())
    slots = fmi_fuzz.small_int_slots(data, seq.offsets["x"])
    assert all(len(data) + PLANT_TAIL[k][0] in slots for k in ("crank_mode", "crank_stop", "gear", "psi_contact"))
    for _ in range(20):
        crafted = seq.with_integer_limit(bytearray(data))
        changed = [i for i in range(fmi_fuzz.HEADER.size, len(data)) if crafted[i] != data[i]]
        assert changed and changed[-1] - changed[0] < 8 and changed[0] >= seq.offsets["x"]
