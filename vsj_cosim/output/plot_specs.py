"""Which figures a run gets: the scenario's [[plots]], one tracking-error figure per tracking metric, and for an
FMU run alone (no [[plots]]) its outputs; and the recorded saturation flags every figure of the run marks.
No matplotlib here: the runner decides what to record and decimate before anything is drawn."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..system.scenario import PlotSpec, Scenario

# Boolean outputs that say an actuator is at its limit: plant.drive_saturated (the rated drive clips the
# command to its torque-speed envelope), controller.saturated (the controller's output limit)
SATURATION_SUFFIX = "saturated"
OUTPUTS_PER_FIGURE = 8  # an FMU run alone: its outputs one panel each, this many panels a figure


@dataclass
class TrackingErrorSpec(PlotSpec):
    """|signal - reference| / |reference| over time, the quantity a `tracking` metric averages."""
    reference: str = ""
    from_time: float | None = None  # the metric's from_time: samples before it are not in the metric


def run_plots(sc: Scenario) -> list[PlotSpec]:
    """Every figure of one run of `sc` (and of each sweep combination), in file order."""
    specs: list[PlotSpec] = list(sc.study.plots)
    for m in sc.study.metrics:
        if m.kind == "tracking":
            specs.append(TrackingErrorSpec(
                title="Tracking error over time", series=[m.signal], ylabel="relative tracking error",
                labels=[f"{m.name}: |{m.signal} - {m.options['reference']}| / |{m.options['reference']}|"],
                reference=str(m.options["reference"]), from_time=m.options.get("from_time")))
    if not sc.study.plots and sc.path is not None and Path(sc.path).suffix == ".fmu":
        outputs = [ref for ref in sc.experiment.record if _numeric(sc, ref) and _causality(sc, ref) == "output"]
        for k in range(0, len(outputs), OUTPUTS_PER_FIGURE):
            chunk = outputs[k:k + OUTPUTS_PER_FIGURE]
            part = f" ({k // OUTPUTS_PER_FIGURE + 1} of {-(-len(outputs) // OUTPUTS_PER_FIGURE)})" \
                if len(outputs) > OUTPUTS_PER_FIGURE else ""
            specs.append(PlotSpec(title=f"Outputs of {Path(sc.path).name}{part}", series=chunk, layout="panels"))
    return specs


def saturation_flags(sc: Scenario) -> list[str]:
    """The recorded Boolean outputs named *saturated (plant.drive_saturated, controller.saturated)."""
    return [ref for ref in sc.experiment.record if ref.rsplit(".", 1)[-1].endswith(SATURATION_SUFFIX)
            and _info(sc, ref) is not None and _info(sc, ref).type == "Boolean"]


def plotted(sc: Scenario) -> list[str]:
    """Every series a figure of the run draws from (the ones the decimation for plots keeps)."""
    refs = []
    for spec in run_plots(sc):
        refs += spec.series
        if isinstance(spec, TrackingErrorSpec):
            refs.append(spec.reference)
    return list(dict.fromkeys(refs + saturation_flags(sc)))


def _info(sc: Scenario, ref: str):
    inst, _dot, var = ref.partition(".")
    return sc.system.variables.get(inst, {}).get(var)


def _numeric(sc: Scenario, ref: str) -> bool:
    info = _info(sc, ref)
    return info is not None and info.type not in ("String", "Binary")


def _causality(sc: Scenario, ref: str) -> str:
    info = _info(sc, ref)
    return info.causality if info is not None else ""
