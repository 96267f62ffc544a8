"""VSJPlant's FMU state, reset and logging, one test body for the FMI 2.0 and the FMI 3.0 build
(fmi3_driver.AnyVersion): get/set and serialization reproduce trajectories bit for bit (in another
instance, in another process), corrupted or foreign serialized bytes are refused with a logged
reason, fmi2Reset/fmi3Reset gives a fresh instance, log categories filter the messages. Run again
against the sanitized builds by tests/test_sanitizers.py (VSJ_FMU_DIR, VSJ_FMU3_DIR)."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fmi3_driver import AnyVersion, fmi3_fmu
from fmu_helpers import build_fingerprint, unzip
from plant_driver import crank_case
from test_plant_fmi import expect_error  # fmi2Error / fmi3Error (3) with a logStatusError reason

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["FMI2", "FMI3"])


@pytest.fixture(scope="module")
def dirs(plant_dir, signal_dir, tmp_path_factory) -> dict[int, dict[str, str]]:
    """The extracted FMI 2.0 and FMI 3.0 builds of VSJPlant and VSJSignal, by version."""
    fmi3 = {name: unzip(fmi3_fmu(name), tmp_path_factory.mktemp(f"{name}_fmi3")) for name in ("VSJPlant", "VSJSignal")}
    return {2: {"VSJPlant": plant_dir, "VSJSignal": signal_dir}, 3: fmi3}


@pytest.fixture
def plant(dirs, version):
    p = AnyVersion(dirs[version]["VSJPlant"], version, "plant")
    yield p
    p.fmu.freeInstance()


def record(p: AnyVersion, t0: float, n: int, h: float = 1e-3) -> np.ndarray:
    """n steps, every output and solver.nEvents (last column) after each; halfway the crank drive is
    reversed (into the lower stop from 0 s, away from it and up through stick-slip from 0.08 s), so a
    restored state has to carry the hybrid modes."""
    outputs = [v.name for v in p.md.modelVariables if v.causality == "output"]
    rows = []
    for k in range(n):
        if k == n // 2:
            p.set(tau_R=-0.2 if t0 == 0.0 else 0.09)
        p.step(t0 + k * h, h)
        rows.append(p.get(*outputs, "solver.nEvents"))
    p.slave.time = t0 + n * h
    return np.array(rows)


@VERSIONS
def test_get_set_fmu_state_reproduces_bit_for_bit(plant):
    crank_case(plant)
    record(plant, 0.0, 80)
    state = plant.get_state()
    first = record(plant, 0.08, 200)
    assert first[-1, -1] - first[0, -1] >= 2  # crank events happen after the state was taken
    plant.set_state(state)
    second = record(plant, 0.08, 200)
    assert np.array_equal(first, second)
    # The state can be re-used (GetFMUstate into an existing state, at 0.28 s) and is independent of later steps.
    plant.get_state(into=state)
    third = record(plant, 0.28, 50)
    plant.set_state(state)
    assert np.array_equal(third, record(plant, 0.28, 50))
    plant.free_state(state)


@VERSIONS
def test_serialized_state_restores_in_another_instance(dirs, version):
    a, b = (AnyVersion(dirs[version]["VSJPlant"], version, name) for name in "ab")
    try:
        crank_case(a)
        record(a, 0.0, 80)
        data = a.serialized()
        first = record(a, 0.08, 200)
        state = b.deserialize(data)  # b is only instantiated: the state carries everything
        b.set_state(state)
        b.free_state(state)
        assert np.array_equal(first, record(b, 0.08, 200))
    finally:
        a.close()
        b.close()


CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    import test_plant_state as t
    from fmi3_driver import AnyVersion
    plant = AnyVersion(sys.argv[2], int(sys.argv[3]), "child")
    state = plant.deserialize(open(sys.argv[4], "rb").read())
    plant.set_state(state)
    np.save(sys.argv[5], t.record(plant, 0.08, 200))
    plant.close()
""")


@VERSIONS
def test_serialized_state_restores_in_another_process(dirs, version, tmp_path):
    plant = AnyVersion(dirs[version]["VSJPlant"], version, "plant")
    try:
        crank_case(plant)
        record(plant, 0.0, 80)
        (tmp_path / "state.bin").write_bytes(plant.serialized())
        first = record(plant, 0.08, 200)
    finally:
        plant.close()
    subprocess.run([sys.executable, "-c", CHILD, str(Path(__file__).parent), dirs[version]["VSJPlant"], str(version),
                    str(tmp_path / "state.bin"), str(tmp_path / "child.npy")], check=True)
    assert np.array_equal(first, np.load(tmp_path / "child.npy"))


def foreign_state(dirs: dict[int, dict[str, str]], version: int, name: str) -> bytes:
    """A serialized state, just initialized, of FMU `name` of FMI version `version`."""
    other = AnyVersion(dirs[version][name], version, "other")
    try:
        other.initialize()
        return other.serialized()
    finally:
        other.close()


CORRUPTIONS = ["flip a byte in the body", "flip a byte in the header", "truncate", "another build's fingerprint",
               "a fingerprint that is not hex digits", "random bytes of the right size",
               "the other FMI version's state of the same model", "another model's state"]


@VERSIONS
@pytest.mark.parametrize("corruption", CORRUPTIONS)
def test_deserialize_rejects_corrupted_or_foreign_bytes(plant, dirs, version, corruption):
    crank_case(plant)
    record(plant, 0.0, 10)
    data = bytearray(plant.serialized())
    reason = plant.c_name("DeserializeFMUState")
    if corruption == "flip a byte in the body":
        data[len(data) // 2] ^= 0x5A
        reason += ": checksum mismatch"
    elif corruption == "flip a byte in the header":
        data[1] ^= 0x01
    elif corruption == "truncate":
        data = data[:-8]
    elif corruption == "another build's fingerprint":  # (tests/test_state_fingerprint.py builds one)
        own = build_fingerprint(dirs[version]["VSJPlant"])
        i = bytes(data).index(own.encode())
        data[i] = ord("0") if data[i] != ord("0") else ord("1")
        other = bytes(data[i:i + 64]).decode()
        reason += f": the state was serialized by another build of VSJPlant (fingerprint {other}), not by this one"
    elif corruption == "a fingerprint that is not hex digits":
        i = bytes(data).index(build_fingerprint(dirs[version]["VSJPlant"]).encode())
        data[i] = ord("%")
        reason += ": bytes are not a serialized VSJPlant state of this version"
    elif corruption == "random bytes of the right size":
        data = bytearray(np.random.default_rng(3).integers(0, 256, len(data), dtype=np.uint8).tobytes())
    elif corruption == "the other FMI version's state of the same model":
        data = bytearray(foreign_state(dirs, 5 - version, "VSJPlant"))
        assert len(data) == len(plant.serialized())  # same layout: only the header tells them apart
        reason += ": bytes are not a serialized VSJPlant state of this version"
    else:
        data = bytearray(foreign_state(dirs, version, "VSJSignal"))
    expect_error(plant, lambda: plant.deserialize(bytes(data)), reason)


@VERSIONS
def test_reset_gives_a_fresh_instance(plant):
    crank_case(plant)
    first = record(plant, 0.0, 150)
    plant.fmu.reset()
    crank_case(plant)
    assert np.array_equal(first, record(plant, 0.0, 150))


@VERSIONS
def test_logging_categories_and_preformatted_messages(plant):
    plant.fmu.setDebugLogging(True, ["logEvents"])
    crank_case(plant)
    record(plant, 0.0, 200)
    events = [m for m in plant.messages if m.category == "logEvents"]
    assert events and all(m.status == 0 for m in events)
    assert any("crank hits the lower stop at 120.000 deg" in m.message for m in events)
    assert not any(m.category in ("logSolver", "logCalls") for m in plant.messages)
    plant.fmu.setDebugLogging(True, [])
    plant.step(plant.slave.time, 1e-3)
    assert any(m.category == "logSolver" for m in plant.messages)
    assert any(m.category == "logCalls" and m.message == plant.c_name("DoStep") for m in plant.messages)
