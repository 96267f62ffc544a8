"""A shipped rated scenario in closed loop with a torque sensor between the plant and the controller:
controller.tau_J = plant.tau_J + offset + noise (white Gaussian, seeded, one value per communication step,
which is the controller's sample period). The plant's own sensor model (plant.tau_J_meas) is another
branch's; until it exists, the tests put the sensor here, between the FMUs, stepped with fmpy directly.

The loop reproduces the master's Gauss-Seidel order of the rated scenarios (kref -> dist -> controller ->
plant: each instance steps on its sources' latest outputs) and its initialization (outputs passed to inputs
once per instance, in that order): with offset = noise = 0 it gives the master's run of the same file with
plant.tau_J wired to controller.tau_J bit for bit (test_torque_sensor.py checks it).

`python tests/torque_sensor_loop.py` prints the tracking table of docs/controller.md section 7.2."""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmu_helpers import Slave

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
# the controller's model off the drawing (K over-estimated by 1.02 * 1.01^4 = 6.1 %) and the other signs
MISMATCH = {"E+2/dT+1": {"spring.E": 206e9 * 1.02, "spring.d_T": 3e-3 * 1.01},
            "E-2/dT-1": {"spring.E": 206e9 * 0.98, "spring.d_T": 3e-3 * 0.99},
            "E+2/dT-1": {"spring.E": 206e9 * 1.02, "spring.d_T": 3e-3 * 0.99},
            "E-2/dT+1": {"spring.E": 206e9 * 0.98, "spring.d_T": 3e-3 * 1.01}}


NOISE_SEEDS = (1, 2, 3, 4)  # the noise case is the mean over these sensor-noise seeds (one run is one draw)


@dataclass
class Run:
    t: np.ndarray
    K: np.ndarray
    K_ref: np.ndarray
    K_scale: np.ndarray
    tau_offset: np.ndarray  # the controller's estimate of the sensor offset (output est_offset)
    tau_J: np.ndarray       # the plant's true joint torque

    def tracking(self, from_time: float = 0.0) -> dict[str, float]:
        """mean, RMS, max of |K - K_ref| / K_ref, as the scenarios' tracking metric (study/metrics.tracking)."""
        from vsj_cosim.study.metrics import tracking
        return tracking(self.t, self.K, self.K_ref, from_time)


def scenario_parameters(name: str) -> dict[str, dict]:
    """Instance -> checked parameters (Enumeration items as their integers) of a shipped scenario."""
    from vsj_cosim.system.scenario import load_scenario
    sc = load_scenario(SCEN / f"{name}.toml", ['controller.mode="stiffnessFF"'])
    return {inst: dict(spec.parameters) for inst, spec in sc.system.instances.items()}


def run(dirs: dict[str, str], scenario: str = "rated_sine_best_nominal", controller: dict | None = None,
        offset: float = 0.0, noise: float = 0.0, seed: int = 1, t_end: float = 2.0, h: float = 1e-3) -> Run:
    """`scenario` with the controller in mode stiffnessEst (plus `controller` on top) and the torque sensor
    tau_J + offset + N(0, noise^2) per step (numpy's default_rng(seed))."""
    params = scenario_parameters(scenario)
    params["controller"].update({"mode": 4, **(controller or {})})
    rng = np.random.default_rng(seed)
    order = ["kref", "dist", "controller", "plant"]
    fmu_of = {"kref": "VSJSignal", "dist": "VSJSignal", "controller": "VSJStiffnessController", "plant": "VSJPlant"}
    s = {n: Slave(dirs[fmu_of[n]], n) for n in order}
    for n in order:
        s[n].enter_initialization(0.0, t_end, **{k.replace(".", "__"): v for k, v in params[n].items()})

    def sensor() -> float:
        return s["plant"].get("tau_J") + offset + (noise * rng.standard_normal() if noise > 0 else 0.0)

    def feed(n: str, tau_meas: float | None) -> None:
        if n == "controller":
            s[n].set(K_ref=s["kref"].get("y"), psi=s["plant"].get("psi"), theta_R=s["plant"].get("theta_R_meas"),
                     tau_J=tau_meas if tau_meas is not None else sensor())
        elif n == "plant":
            s[n].set(tau_R=s["controller"].get("tau_R"), tau_R_dist=s["dist"].get("y"))

    try:
        for n in order:
            feed(n, None)
        for n in order:
            s[n].fmu.exitInitializationMode()
        steps = int(round(t_end / h))
        rec = np.empty((steps + 1, 5))

        # an FMU from before issue 23 (the "before" figures) has no est_offset
        has_offset = "est_offset" in s["controller"].vr

        def record(i: int) -> None:
            rec[i] = (s["plant"].get("K"), s["kref"].get("y"), s["controller"].get("K_scale"),
                      s["controller"].get("est_offset") if has_offset else np.nan, s["plant"].get("tau_J"))
        record(0)
        for i in range(steps):
            for n in order:
                feed(n, None)
                s[n].fmu.doStep(i * h, h)
            record(i + 1)
    finally:
        for n in order:
            s[n].close()
    t = np.arange(steps + 1) * h
    return Run(t, rec[:, 0], rec[:, 1], rec[:, 2], rec[:, 3], rec[:, 4])


def main() -> None:
    """The table of docs/controller.md 7.2; `PARAM=VALUE` arguments set controller parameters on top
    (`python tests/torque_sensor_loop.py est.offsetPrior=0`)."""
    import tempfile

    from fmu_helpers import unzip
    from vsj_cosim.fmi import fmus
    names = ("VSJPlant", "VSJSignal", "VSJStiffnessController")
    fmus.ensure_built(list(names))
    extra: dict[str, float] = {}
    for arg in sys.argv[1:]:
        key, _, value = arg.partition("=")
        extra[key] = float(value)
    print("controller", extra)
    with tempfile.TemporaryDirectory() as tmp:
        dirs = {n: unzip(fmus.own_fmu_path(n), Path(tmp) / n) for n in names}
        for scen in ("rated_sine_best_nominal", "rated_random_best_nominal"):
            for case, model in [("exact", {}), *MISMATCH.items()]:
                cells = []
                for label, off, rms in (("ideal", 0.0, 0.0), ("offset", 0.05, 0.0), ("noise", 0.0, 0.05),
                                        ("both", 0.05, 0.05)):
                    seeds = NOISE_SEEDS if rms > 0 else (1,)
                    means = [run(dirs, scen, {**model, **extra}, offset=off, noise=rms, seed=seed).tracking()["mean"]
                             for seed in seeds]
                    cells.append(f"{label} {100 * np.mean(means):.3f} %" +
                                 (f" (seeds {min(seeds)}-{max(seeds)}: max {100 * max(means):.3f} %)" if rms > 0 else ""))
                print(f"{scen:18s} {case:9s} " + " | ".join(cells), flush=True)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
