"""Static design analysis of the SCM-VSJ (paper Section 2.3, Figs. 8-12, Eqs. 1-4).

The characteristic curves are read from the plant FMU's outputs (l, K, tau_spring, tau_J, F_B, tau_f after
initialization at a given crank angle and deflection), so the physics lives once, in C. Only the crank
slider synthesis (Eqs. 1-3, pure geometry that is not in the FMU) is computed here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import fmi1, fmi2

from ..fmi import log as fmu_log, fmus
from ..fmi.log import FmuLog

DEG = math.pi / 180.0

ERRATUM = ("Eqs. 19-22 of the paper print the stiffness denominator as (l^3 + 3 L^2); Eq. 17 and the beam "
           "superposition (Eqs. 9-16) give (l^3 + 3 L l^2), the only form that reproduces the paper's upper bound "
           "3968 N.m/rad at l = 9.6 mm. The plant FMU uses the corrected form.")
K_RANGE_NOTE = ("The paper reports K in [368, 3968] N.m/rad. With the corrected Eq. 22 at psi = 0, the crank range "
                "[120, 190] deg gives l in [9.680, 30.272] mm and K in [354.1, 3901.1] N.m/rad; 3968 belongs to "
                "l = 9.6 mm and 368 to l = 29.74 mm (theta_R = 187.3 deg), i.e. the paper's rounded l range.")
FIG9_NOTE = ("The paper's Fig. 9 text says the deflection reaches 'not more than 8 deg' at the reducer's rated "
             "25 N.m; by Eq. 20 it is at most asin(25/K_min) = 4.05 deg at l = 30.27 mm (4.03 deg at the paper's 30.2 mm), well inside the 8 deg baffle.")


@dataclass
class Synthesis:
    theta_deg: float
    stroke_mm: float
    R_c: float
    cos_beta: float
    L1: float
    L2: float
    L3: float
    gamma_min_deg: float


def crank_synthesis(theta_deg: float = 20.0, stroke_mm: float = 30.0) -> Synthesis:
    """Eqs. 1-3: crank slider with the best transmission angle for polar angle theta and stroke H (mm)."""
    th = theta_deg * DEG
    r_c = stroke_mm / (2.0 * math.sin(th))
    s = math.sin(th / 2.0)
    cos_b = (math.sqrt(s * s + 4.0) - s) / 2.0
    beta = math.acos(cos_b)
    l1 = 2.0 * r_c * cos_b * s
    l2 = 2.0 * r_c * math.sin(beta) * math.cos(th / 2.0)
    l3 = r_c * (math.cos(th) - math.cos(2.0 * beta))   # Eq. 2 writes R: it is R_c
    return Synthesis(theta_deg, stroke_mm, r_c, cos_b, l1, l2, l3, transmission_angle(l1, l2, l3))


GEOMETRY = ("spring.L", "spring.d_cube", "crank.L0", "crank.L1", "crank.L2", "crank.L3")


def effective_length(theta_r: np.ndarray, geometry: dict[str, float]) -> np.ndarray:
    """Eqs. 23-27, the crank slider's kinematics alone (NaN where the slider cannot be assembled): for Fig. 8
    over the paper's whole 0-190 deg. The FMU evaluates l only where it rises (its usable crank range); below
    that branch this pure geometry, like the synthesis above, is not in the FMU."""
    g = geometry
    s = (g["crank.L3"] - g["crank.L1"] * np.cos(theta_r)) / g["crank.L2"]  # sin(theta_L), Eq. 24
    with np.errstate(invalid="ignore"):
        l4 = g["crank.L1"] * np.sin(theta_r) + g["crank.L2"] * np.sqrt(1.0 - s * s)
    return np.where(np.abs(s) < 1.0, g["spring.L"] + 0.5 * g["spring.d_cube"] - g["crank.L0"] - l4, np.nan)


def transmission_angle(l1: float, l2: float, l3: float) -> float:
    """Eq. 3: minimum transmission angle (deg)."""
    return math.degrees(math.acos((l1 + l3) / l2))


class PlantProbe:
    """Evaluates the plant FMU's static outputs at (theta_R, psi) by re-initializing one instance."""

    OUTPUTS = ("l", "K", "tau_spring", "tau_J", "F_B", "tau_f", "K_min", "K_max")

    def __init__(self, fmu: Path, parameters: dict[str, float] | None = None):
        self.md = fmus.model_description(fmu)
        self.dir = str(fmus.unzipped(fmu))  # the master's extraction cache: never deleted here
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        # The master's process-wide logger callback (see vsj_cosim.fmi.log): a callback of our own
        # could be freed while fmpy's native proxy still points at it. Rejected points log errors,
        # which are expected here and kept silent (the last ones: self.log.report("design")).
        self.log = FmuLog(lambda _msg: None)
        self.callbacks = fmu_log.activate(self.log)
        self.parameters = dict(parameters or {})
        self._new_instance()

    def _new_instance(self) -> None:
        self.slave = fmi2.FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                                    modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="design")
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=False)
        self.fresh = True

    def evaluate(self, theta_r: float, psi: float = 0.0, theta_r_min: float | None = None) -> dict[str, float] | None:
        """The FMU's outputs after initialization; None if the FMU rejects the point (its message in
        self.log.report("design"))."""
        if not self.fresh:
            self.slave.reset()
        self.fresh = False
        params = dict(self.parameters)
        params.update({"theta_R_start": theta_r, "phi_1_start": psi, "phi_2_start": 0.0})
        if theta_r_min is not None:
            params["crank.theta_R_min"] = theta_r_min
        try:
            self.slave.setReal([self.vr[k] for k in params], list(params.values()))
            # Fig. 12 is Eq. 29, with the lever L3 (clamp.lever = eccentricity); the FMU's default is the
            # kinematic lever |dl/dtheta_R| (docs/model.md section 2a)
            self.slave.setInteger([self.vr["clamp.lever"]], [1])
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
            self.slave.exitInitializationMode()
        except fmi1.FMICallException:
            self.slave.fmi2FreeInstance(self.slave.component)
            self._new_instance()
            return None
        vals = self.slave.getReal([self.vr[k] for k in self.OUTPUTS])
        return dict(zip(self.OUTPUTS, vals))

    def close(self) -> None:
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()
        fmu_log.deactivate()


def _solve_l(probe: PlantProbe, target: float, theta: np.ndarray, l: np.ndarray) -> float:
    """Crank angle (deg) where the FMU's l equals target, by bisection on the grid interval holding it."""
    i = int(np.searchsorted(l, target))
    if i == 0 or i >= len(l):
        return float("nan")
    lo, hi = float(theta[i - 1]), float(theta[i])
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        r = probe.evaluate(mid * DEG, 0.0, theta_r_min=min(mid, 120.0) * DEG)
        if r is None:
            return float("nan")
        lo, hi = (mid, hi) if r["l"] < target else (lo, mid)
    return 0.5 * (lo + hi)


def _solve_k(probe: PlantProbe, target: float, lo: float = 120.0, hi: float = 190.0) -> float:
    """Crank angle (deg) where the FMU's K(psi = 0) equals target (K falls as theta_R rises)."""
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if probe.evaluate(mid * DEG)["K"] > target else (lo, mid)
    return 0.5 * (lo + hi)


def characteristic_curves(fmu: Path, theta_deg: np.ndarray | None = None) -> dict:
    """Figs. 8, 9, 10, 12 and the stiffness range, read from the plant FMU."""
    probe = PlantProbe(fmu)
    try:
        # Fig. 8: the paper plots l over [0, 190] deg. The FMU accepts a crank range only where l rises
        # (Eq. 27 as a monotonic map), so the lower stop is moved down point by point as far as it allows.
        fig8_theta, fig8_l = [], []
        for t in np.arange(0.0, 190.0 + 1e-9, 1.0):
            r = probe.evaluate(t * DEG, 0.0, theta_r_min=min(t, 120.0) * DEG)
            if r is not None:
                fig8_theta.append(t)
                fig8_l.append(r["l"])
        fig8_theta, fig8_l = np.array(fig8_theta), np.array(fig8_l)
        theta = np.arange(120.0, 190.0 + 1e-9, 1.0) if theta_deg is None else np.asarray(theta_deg, float)
        base = [probe.evaluate(t * DEG) for t in theta]
        l = np.array([b["l"] for b in base])
        k0 = np.array([b["K"] for b in base])
        # Fig. 10: K(l, psi) for psi in [-8, 8] deg
        psi_deg = np.arange(-8.0, 8.0 + 1e-9, 1.0)
        k_grid = np.array([[probe.evaluate(t * DEG, p * DEG)["K"] for p in psi_deg] for t in theta])
        # Fig. 9: psi(T, l), inverting the FMU's spring torque tau_spring(psi) on a fine grid
        psi_fine = np.linspace(0.0, 8.0, 161) * DEG
        torque_grid = np.array([[probe.evaluate(t * DEG, p)["tau_spring"] for p in psi_fine] for t in theta])
        torques = np.linspace(0.0, 25.0, 51)
        psi_of_t = np.array([np.interp(torques, row, psi_fine, right=np.nan) for row in torque_grid])
        # Fig. 12: resistance moment at the external torque T = 20 N.m, f = 0.1 (the FMU's default clamp.f)
        t_ext = 20.0
        psi20 = np.array([np.interp(t_ext, row, psi_fine) for row in torque_grid])
        at20 = [probe.evaluate(t * DEG, p) for t, p in zip(theta, psi20)]
        # The paper's l bounds 9.6 / 30.2 mm: crank angles giving them (Fig. 8 curve, rising branch), then K there
        th96 = _solve_l(probe, 9.6e-3, fig8_theta, fig8_l)
        th302 = _solve_l(probe, 30.2e-3, fig8_theta, fig8_l)
        r96 = probe.evaluate(th96 * DEG, 0.0, theta_r_min=th96 * DEG) if th96 == th96 else None
        k96 = r96["K"] if r96 else float("nan")
        r302 = probe.evaluate(th302 * DEG) if th302 == th302 else None
        k302 = r302["K"] if r302 else float("nan")
        th368 = _solve_k(probe, 368.0)
        limits = probe.evaluate(150 * DEG)
        geometry = {v.name: float(v.start) for v in probe.md.modelVariables if v.name in GEOMETRY}
    finally:
        probe.close()
    kin_theta = np.arange(0.0, 190.0 + 1e-9, 1.0)
    return {
        "fig8": {"theta_deg": fig8_theta, "l": fig8_l, "theta_deg_kinematics": kin_theta,
                 "l_kinematics": effective_length(kin_theta * DEG, geometry)},
        "theta_deg": theta, "l": l, "K0": k0,
        "fig10": {"psi_deg": psi_deg, "K": k_grid},
        "fig9": {"torque": torques, "psi": psi_of_t},
        "fig12": {"T": t_ext, "tau_f": np.array([a["tau_f"] for a in at20]),
                  "tau_J": np.array([a["tau_J"] for a in at20]), "F_B": np.array([a["F_B"] for a in at20])},
        "range": {"l_min": float(l.min()), "l_max": float(l.max()), "K_min": float(k0.min()),
                  "K_max": float(k0.max()), "K_min_fmu": limits["K_min"], "K_max_fmu": limits["K_max"],
                  "theta_at_l_9.6mm": th96, "theta_at_l_30.2mm": th302, "K_at_l_9.6mm": k96,
                  "K_at_l_30.2mm": k302, "theta_at_K_368": th368,
                  "psi_max_at_25Nm_deg": float(np.nanmax(psi_of_t[:, -1]) / DEG)},
    }
