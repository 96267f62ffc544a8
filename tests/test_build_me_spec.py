"""model.toml's Model Exchange declarations (vsj_cosim.fmubuild.spec): a derivative names a continuous Real
state, each state has one derivative, event indicators are continuous Real locals or outputs, and both need
"ME" in [model].interfaces; each mistake is refused naming the file and the variable. The generated XML and
C header count and order them as model.toml does."""
from __future__ import annotations

import re

import pytest

from vsj_cosim.fmubuild import builder, c_header, spec, xml_fmi2, xml_fmi3
from vsj_cosim.fmubuild.spec import BuildError


def _plant_with(tmp_path, old: str, new: str, count: int = 1):
    src = (builder.model_folders(["VSJPlant"])[0] / "model.toml").read_text()
    assert src.count(old) >= count, old
    folder = tmp_path / "VSJPlant"
    folder.mkdir()
    (folder / "model.toml").write_text(src.replace(old, new, count))
    return folder


@pytest.mark.parametrize("old, new, message", [
    ('derivative = "psi"', 'derivative = "nope"', r"variable 'der\(psi\)': derivative = 'nope' must name"),
    ('derivative = "w_1"', 'derivative = "psi"', r"variable 'der\(w_1\)': state 'psi' already has a derivative"),
    ('derivative = "psi"', 'derivative = "tau_M"', r"derivative = 'tau_M' must name a continuous Real local or output"),
    ('derivative = "psi"', 'derivative = "der(w_1)"', r"must name .* not itself a derivative"),
    ('name = "event.drive"\ncausality = "local"', 'name = "event.drive"\ncausality = "local"\ntype = "Integer"',
     r"variable 'event.drive' is an event indicator: it must be a continuous Real local or output"),
    ('eventIndicator = true', 'eventIndicator = 1', r"variable 'event.crankA': eventIndicator must be true or false"),
    ('derivative = "psi"', 'derivative = ""', r"variable 'der\(psi\)': derivative must be the name of a state, got ''"),
    ('interfaces = ["CS", "ME"]', 'interfaces = ["CS"]', r"variable 'der\(psi\)' is a derivative, but \[model\]"),
])
def test_bad_model_exchange_declarations_are_refused(tmp_path, old, new, message):
    folder = _plant_with(tmp_path, old, new)
    with pytest.raises(BuildError, match=message) as err:
        spec.load_model(folder, builder.common_dir())
    assert str(folder / "model.toml") in str(err.value)


def test_the_generated_files_agree_with_model_toml():
    model = builder.load_model(builder.model_folders(["VSJPlant"])[0])
    header = c_header.generate_header(model)
    assert "#define MODEL_N_STATES 16 " in header and "#define MODEL_N_EVENT_INDICATORS 5" in header
    assert "#define MODEL_STATE_VRS { vr_psi, vr_w_1, vr_phi_2, vr_w_2, vr_theta_R, vr_state_w_R," in header
    units = spec.load_units(builder.common_dir())
    x2, x3 = xml_fmi2.generate_model_description(model, units), xml_fmi3.generate_model_description(model, units)
    assert 'numberOfEventIndicators="5"' in x2 and 'completedIntegratorStepNotNeeded="false"' in x2
    assert 'needsCompletedIntegratorStep="true"' in x3
    by_vr = {v.vr: v for v in model.variables}
    # FMI 2.0 refers to the state by its 1-based index, FMI 3.0 by its value reference
    for m in re.finditer(r'derivative="(\d+)"', x2):
        assert by_vr[int(m.group(1)) - 1] in model.states
    assert [by_vr[int(m)].name for m in re.findall(r'<EventIndicator valueReference="(\d+)"/>', x3)] == \
        [v.name for v in model.event_indicators]
    assert len(re.findall(r"<ContinuousStateDerivative ", x3)) == 16
    controller = builder.load_model(builder.model_folders(["VSJStiffnessController"])[0])
    assert "#define MODEL_N_STATES 0 " in c_header.generate_header(controller)
    assert "<ModelExchange" not in xml_fmi2.generate_model_description(controller, units)
