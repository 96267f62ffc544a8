"""FMU states carry their build's fingerprint (vsj_cosim.fmubuild.fingerprint: SHA-256 of model.toml and
of every source file of the FMU): a state made by another build of the same model is refused with
fmi2Error / fmi3Error and a logged reason naming both fingerprints, even where the GUID and the state's
size are the same (a change in a C comment or a define leaves both as they were). VSJSignal, built from
copies of fmu_src/ into temporary folders, FMI 2.0 and 3.0."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fmi3_driver import AnyVersion, fmi3_fmu
from fmu_helpers import build_fingerprint, unzip
from test_plant_fmi import expect_error
from vsj_cosim.fmubuild import builder
from vsj_cosim.resources import fmu_sources

pytestmark = pytest.mark.slow  # builds FMU variants: the full tier only

NAME = "VSJSignal"
# a variant: (file under the copied fmu_src/, text appended to it); None: the copy as it is
VARIANTS = {"unchanged copy": None,
            "a comment in model.c": (f"{NAME}/model.c", "\n/* a comment: the code is the same */\n"),
            "a define in the common layer": ("common/fmu_core.h", "\n#define FMU_CORE_VARIANT 1\n")}
RANDOM = dict(mode=4, mean=0.0, variance=2.5e-5, bandwidth=10.0, seed=7)


def build_variant(folder: Path, version: int, change: tuple[str, str] | None) -> str:
    """VSJSignal built for FMI `version` from a copy of its folder and of common/ in `folder`, with
    `change` applied; returns the extracted FMU."""
    src = folder / "fmu_src"
    for part in (NAME, "common"):
        shutil.copytree(fmu_sources() / part, src / part)
    if change is not None:
        path = src / change[0]
        path.write_text(path.read_text() + change[1])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(builder, "common_dir", lambda: src / "common")
        fmu, _ = builder.build_model(src / NAME, folder / "out", fmi=version)
    return unzip(fmu, folder / "unzipped")


@pytest.fixture(scope="module", params=[2, 3], ids=["FMI2", "FMI3"])
def builds(request, signal_fmu, tmp_path_factory) -> dict[str, tuple[int, str]]:
    """The regular build ("regular") and the variants, extracted: name -> (FMI version, folder)."""
    version = request.param
    regular = signal_fmu if version == 2 else fmi3_fmu(NAME)
    out = {"regular": (version, unzip(regular, tmp_path_factory.mktemp(f"regular{version}")))}
    for i, (name, change) in enumerate(VARIANTS.items()):
        out[name] = (version, build_variant(tmp_path_factory.mktemp(f"variant{version}_{i}"), version, change))
    return out


def steps(s: AnyVersion, t0: float, n: int = 50, h: float = 1e-3) -> list[float]:
    """n steps from t0; the signal y after each."""
    out = []
    for k in range(n):
        s.step(t0 + k * h, h)
        out += s.get("y")
    return out


def instance(builds: dict[str, tuple[int, str]], name: str) -> AnyVersion:
    """An instance of build `name`, initialized and 50 ms on (the random signal's filter holds state)."""
    version, folder = builds[name]
    s = AnyVersion(folder, version, name.replace(" ", "_"))
    s.initialize(**RANDOM)
    steps(s, 0.0)
    return s


def test_the_fingerprint_follows_the_sources_and_not_the_folder(builds):
    fp = {name: build_fingerprint(folder) for name, (_v, folder) in builds.items()}
    assert fp["unchanged copy"] == fp["regular"]  # another folder, the same sources
    changed = [fp[name] for name in VARIANTS if VARIANTS[name] is not None]
    assert len(set(changed) | {fp["regular"]}) == len(changed) + 1
    # the GUID and the rest of modelDescription.xml are the same: only the fingerprint tells the builds apart
    md = {name: (Path(folder) / "modelDescription.xml").read_bytes() for name, (_v, folder) in builds.items()}
    assert all(text == md["regular"] for text in md.values())


def test_a_state_of_the_same_sources_restores_in_another_build(builds):
    a, b = instance(builds, "regular"), instance(builds, "unchanged copy")
    try:
        data = a.serialized()
        expected = steps(a, 0.05)
        state = b.deserialize(data)
        b.set_state(state)
        b.free_state(state)
        assert np.ptp(expected) > 0.0 and steps(b, 0.05) == expected
    finally:
        a.fmu.freeInstance()
        b.fmu.freeInstance()  # in the error state after a refusal: no terminate


@pytest.mark.parametrize("variant", [name for name in VARIANTS if VARIANTS[name] is not None])
@pytest.mark.parametrize("direction", ["regular -> variant", "variant -> regular"])
def test_a_serialized_state_of_another_build_is_refused(builds, variant, direction):
    source, target = ("regular", variant) if direction == "regular -> variant" else (variant, "regular")
    a, b = instance(builds, source), instance(builds, target)
    try:
        data = a.serialized()
        assert len(data) == len(b.serialized())  # the same size: the header's fingerprint tells them apart
        fa, fb = build_fingerprint(builds[source][1]), build_fingerprint(builds[target][1])
        expect_error(b, lambda: b.deserialize(data),
                     f"{b.c_name('DeserializeFMUState')}: the state was serialized by another build of {NAME} "
                     f"(fingerprint {fa}), not by this one (fingerprint {fb})")
    finally:
        a.fmu.freeInstance()
        b.fmu.freeInstance()  # in the error state after a refusal: no terminate


@pytest.mark.parametrize("variant", [name for name in VARIANTS if VARIANTS[name] is not None])
def test_an_fmu_state_of_another_build_is_refused(builds, variant):
    """The same in one process: the state pointer of one build handed to the other's SetFMUstate."""
    a, b = instance(builds, "regular"), instance(builds, variant)
    state = a.get_state()
    try:
        fa, fb = build_fingerprint(builds["regular"][1]), build_fingerprint(builds[variant][1])
        expect_error(b, lambda: b.set_state(state),
                     f"{b.c_name('SetFMUState')}: FMUstate comes from another build of {NAME} (fingerprint {fa}), "
                     f"not from this one (fingerprint {fb})")
    finally:
        a.free_state(state)
        a.fmu.freeInstance()
        b.fmu.freeInstance()  # in the error state after a refusal: no terminate
