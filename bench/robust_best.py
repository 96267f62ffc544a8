"""Writes the shipped robust stiffness-controller configuration into its scenarios (issue 23 item 2).

    .venv/bin/python bench/robust_best.py            # rewrite the four files from their sources
    .venv/bin/python bench/robust_best.py --check    # exit 1 if a file differs from what it would write

One controller configuration (CONTROLLER: mode, gains, estimator settings), tuned by the command in TUNE_COMMAND
with `vsj-cosim tune --robust`, goes into

* scenarios/rated_sine_best.toml, rated_random_best.toml: rated_sine / rated_random (the joint as built:
  electrical drive, spring reaction, kinematic lever) with that controller and the torque sensor wired
  (plant.tau_J_meas -> controller.tau_J, which mode stiffnessEst needs);
* scenarios/rated_sine_best_uncertain.toml, rated_random_best_uncertain.toml: the same under
  rated_*_uncertain's [uncertainty] plus the torque sensor's offset and noise (the mode reads tau_J).

The sources are read, not copied by hand, so the joint, references, metrics and plots stay those of rated_*.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"

# The drive as the controller knows it, from the datasheet (Table 1's rating read at the motor shaft, a 12 V supply,
# the driver's 1 kHz current loop): docs/controller.md 7.7. With the current-controlled driver the back-EMF k w acts
# on the current loop as a disturbance; its PI rejects it only at the loop's bandwidth w_c = 2 pi f_c, so a motor
# acceleration a costs the delivered torque (k^2 / (R w_c)) a: the motor seems heavier by J_el = k^2 / (R w_c)
# (4.3e-6 kg.m2, 1.44 x J_R = 3e-6). The nominal gains, tuned on the torque-envelope drive, are scaled by
# (J_R + J_el) / J_R so that the loop the PID closes keeps its crossover and margins.
J_R, N_R = 3e-6, 19.0                     # Table 5 (motor inertia), the gearbox ratio
V, TAU_RATED = 12.0, 0.2                  # supply (docs/model.md 2a) and Table 1's rated torque at the motor shaft
W_NOLOAD, W_RATED = 48.69468613064179, 41.36430327226561  # 465 and 395 r/min at the motor shaft
F_CURRENT = 1000.0                        # the driver's current-loop bandwidth (Hz), its datasheet figure
K_T = V / W_NOLOAD                        # torque constant = back-EMF constant of a PM DC motor at full voltage
R_A = K_T * V / (TAU_RATED * W_NOLOAD / (W_NOLOAD - W_RATED))  # armature resistance from the stall torque
J_EL = K_T ** 2 / (R_A * 2.0 * math.pi * F_CURRENT)
SCALE = (J_R + J_EL) / J_R

# The nominal-only tuning (docs/controller.md 7.5, rated_*_best_nominal) the start point is derived from.
NOMINAL_GAINS = {"pid.Kp": 7.285458950088073, "pid.Ki": 1682.7295187847774, "pid.Kd": 0.03600611744230602}


def derived_start() -> dict[str, object]:
    """The nominal-only gains scaled for the apparent inertia, the feed-forward's inertia J_R N_R scaled alike, its
    other settings the nominal tuning's, and the drive-model features on (the start of TUNE_COMMAND)."""
    return {**{k: v * SCALE for k, v in NOMINAL_GAINS.items()}, "pid.Tf": 2.6004606332592726e-05,
            "ff.lead": -0.0009607174996336398, "ff.Tf": 0.0014080820265174043, "ff.wSmooth": 0.00979891547048286,
            "ff.f": 0.07434187576214002, "ff.J": (J_R + J_EL) * N_R, "ff.B": 7.4e-5 * N_R,
            "corr.k": 0.7755312574498197}


# The shipped configuration (the result of TUNE_COMMAND; the estimator settings not varied are the FMU's defaults,
# stated so that the files say what the controller does).
CONTROLLER: dict[str, object] = {
    "mode": "stiffnessEst",
    "pid.Kp": 17.83080000000001,
    "pid.Ki": 4118.389999999999,
    "pid.Kd": 0.088123,
    "pid.Tf": 2.600460000000002e-05,
    "ff.lead": -0.0009607169999999998,
    "ff.Tf": 0.005700272019656539,
    "ff.wSmooth": 0.012696330294033468,
    "ff.f": 0.0743419,
    "ff.J": 0.00013950399999999998,
    "ff.B": 0.0014059999999999997,
    "corr.k": 1.371438736622187,
    "est.tol": 0.10000000000000002,
    "est.T": 5.942511137185089,
    "est.cPrior": 0.2818382931264455,
    "est.offsetPrior": 0.02000000000000001,
    "est.backlash": True,
    "est.backlashPrior": 0.017453292519943292,
    "ff.currentLoopBandwidth": F_CURRENT,
    "ff.reaction": True,
    "ff.lever": "kinematic",
}
TUNE_COMMAND = ("`vsj-cosim tune rated_sine_best rated_random_best --vary controller.pid.Kp=1:100:log --vary controller.pid.Ki=100:30000:log --vary controller.pid.Kd=5e-3:0.5:log --vary controller.pid.Tf=1e-5:1e-2:log --vary controller.ff.lead=-0.005:0.02 --vary controller.ff.Tf=1e-4:5e-2:log --vary controller.ff.wSmooth=1e-3:1:log --vary controller.ff.f=0.02:0.3 --vary controller.ff.J=1e-5:1e-3:log --vary controller.ff.B=1e-4:1e-2:log --vary controller.corr.k=0.1:200:log --vary controller.est.tol=0.005:0.3:log --vary controller.est.T=0.5:50:log --vary controller.est.cPrior=0.01:1:log --vary controller.est.offsetPrior=0.01:1:log --start controller.pid.Kp=17.8308 --start controller.pid.Ki=4118.39 --start controller.pid.Kd=0.088123 --start controller.pid.Tf=2.60046e-05 --start controller.ff.lead=-0.000960717 --start controller.ff.Tf=0.00140808 --start controller.ff.wSmooth=0.00979892 --start controller.ff.f=0.0743419 --start controller.ff.J=0.000139504 --start controller.ff.B=0.001406 --start controller.corr.k=0.775531 --start controller.est.tol=0.1 --start controller.est.T=5 --start controller.est.cPrior=0.1 --start controller.est.offsetPrior=0.1 --objective tracking.mean --robust worst --case nominal: --case E+2_dT+1:controller.spring.E=210.12e9,controller.spring.d_T=3.03e-3 --case E-2_dT-1:controller.spring.E=201.88e9,controller.spring.d_T=2.97e-3 --case E+2_dT-1:controller.spring.E=210.12e9,controller.spring.d_T=2.97e-3 --case E-2_dT+1:controller.spring.E=201.88e9,controller.spring.d_T=3.03e-3 --case J_R_x0.5:plant.adjMotor.J=1.5e-6 --case J_R_x2:plant.adjMotor.J=6e-6 --case backlash_0.5deg:plant.adjGear.backlash=0.008726646259971648 --case sensor_0.05:plant.tauSensor.offset=0.05,plant.tauSensor.noise=0.05 --method local --max-evals 450 --jobs 2 --suffix _robust`, then `vsj-cosim tune rated_sine_best rated_random_best --vary controller.pid.Kp=1:100:log --vary controller.pid.Ki=100:30000:log --vary controller.pid.Kd=5e-3:0.5:log --vary controller.pid.Tf=1e-5:1e-2:log --vary controller.ff.lead=-0.005:0.02 --vary controller.ff.Tf=1e-4:5e-2:log --vary controller.ff.wSmooth=1e-3:1:log --vary controller.ff.f=0.02:0.3 --vary controller.ff.J=1e-5:1e-3:log --vary controller.ff.B=1e-4:1e-2:log --vary controller.corr.k=0.1:200:log --vary controller.est.tol=0.005:0.3:log --vary controller.est.T=0.5:50:log --vary controller.est.cPrior=0.01:1:log --vary controller.est.offsetPrior=0.01:1:log --start controller.pid.Kp=17.83080000000001 --start controller.pid.Ki=4118.389999999999 --start controller.pid.Kd=0.088123 --start controller.pid.Tf=2.600460000000002e-05 --start controller.ff.lead=-0.0009607169999999998 --start controller.ff.Tf=0.0035766202457417637 --start controller.ff.wSmooth=0.00979892 --start controller.ff.f=0.0743419 --start controller.ff.J=0.00013950399999999998 --start controller.ff.B=0.0014059999999999997 --start controller.corr.k=0.7755310000000002 --start controller.est.tol=0.10000000000000002 --start controller.est.T=4.999999999999998 --start controller.est.cPrior=0.10000000000000002 --start controller.est.offsetPrior=0.02 --objective tracking.mean --robust worst --case nominal: --case E+2_dT+1:controller.spring.E=210.12e9,controller.spring.d_T=3.03e-3 --case E-2_dT-1:controller.spring.E=201.88e9,controller.spring.d_T=2.97e-3 --case E+2_dT-1:controller.spring.E=210.12e9,controller.spring.d_T=2.97e-3 --case E-2_dT+1:controller.spring.E=201.88e9,controller.spring.d_T=3.03e-3 --case J_R_x0.5:plant.adjMotor.J=1.5e-6 --case J_R_x2:plant.adjMotor.J=6e-6 --case backlash_0.5deg:plant.adjGear.backlash=0.008726646259971648 --case sensor_0.05:plant.tauSensor.offset=0.05,plant.tauSensor.noise=0.05 --method local --max-evals 250 --jobs 2 --suffix _robust`, then with the backlash estimate on `vsj-cosim tune rated_sine_best rated_random_best --set controller.est.backlash=true --vary controller.pid.Kp=1:100:log --vary controller.pid.Ki=100:30000:log --vary controller.pid.Kd=5e-3:0.5:log --vary controller.ff.lead=-0.005:0.02 --vary controller.ff.Tf=1e-4:5e-2:log --vary controller.ff.wSmooth=1e-3:1:log --vary controller.ff.f=0.02:0.3 --vary controller.ff.J=1e-5:1e-3:log --vary controller.corr.k=0.1:200:log --vary controller.est.T=0.5:50:log --vary controller.est.backlashPrior=1e-3:0.1:log --start controller.pid.Kp=17.83080000000001 --start controller.pid.Ki=4118.389999999999 --start controller.pid.Kd=0.088123 --start controller.ff.lead=-0.0009607169999999998 --start controller.ff.Tf=0.0035766202457417637 --start controller.ff.wSmooth=0.00979892 --start controller.ff.f=0.0743419 --start controller.ff.J=0.00013950399999999998 --start controller.corr.k=0.7755310000000002 --start controller.est.T=4.999999999999998 --start controller.est.backlashPrior=0.017453292519943295 --objective tracking.mean --case nominal: --case E+2_dT+1:controller.spring.E=210.12e9,controller.spring.d_T=3.03e-3 --case E-2_dT-1:controller.spring.E=201.88e9,controller.spring.d_T=2.97e-3 --case E+2_dT-1:controller.spring.E=210.12e9,controller.spring.d_T=2.97e-3 --case E-2_dT+1:controller.spring.E=201.88e9,controller.spring.d_T=3.03e-3 --case J_R_x0.5:plant.adjMotor.J=1.5e-6 --case J_R_x2:plant.adjMotor.J=6e-6 --case backlash_0.5deg:plant.adjGear.backlash=0.008726646259971648 --case sensor_0.05:plant.tauSensor.offset=0.05,plant.tauSensor.noise=0.05 --method local --max-evals 300 --suffix _robust --robust worst`, then `vsj-cosim tune rated_sine_best rated_random_best --set controller.est.backlash=true --vary controller.pid.Kp=1:100:log --vary controller.pid.Ki=100:30000:log --vary controller.pid.Kd=5e-3:0.5:log --vary controller.ff.lead=-0.005:0.02 --vary controller.ff.Tf=1e-4:5e-2:log --vary controller.ff.wSmooth=1e-3:1:log --vary controller.ff.f=0.02:0.3 --vary controller.ff.J=1e-5:1e-3:log --vary controller.corr.k=0.1:200:log --vary controller.est.T=0.5:50:log --vary controller.est.backlashPrior=1e-3:0.1:log --vary controller.pid.Tf=1e-5:1e-2:log --vary controller.ff.B=1e-4:1e-2:log --vary controller.est.tol=0.005:0.3:log --vary controller.est.cPrior=0.01:1:log --vary controller.est.offsetPrior=0.005:1:log --start controller.pid.Kp=17.83080000000001 --start controller.pid.Ki=4118.389999999999 --start controller.pid.Kd=0.088123 --start controller.ff.lead=-0.0009607169999999998 --start controller.ff.Tf=0.0035766202457417637 --start controller.ff.wSmooth=0.012696330294033468 --start controller.ff.f=0.0743419 --start controller.ff.J=0.00013950399999999998 --start controller.corr.k=1.371438736622187 --start controller.est.T=5.942511137185089 --start controller.est.backlashPrior=0.017453292519943292 --start controller.pid.Tf=2.600460000000002e-05 --start controller.ff.B=0.0014059999999999997 --start controller.est.tol=0.10000000000000002 --start controller.est.cPrior=0.19952623149688806 --start controller.est.offsetPrior=0.02 --objective tracking.mean --case nominal: --case E+2_dT+1:controller.spring.E=210.12e9,controller.spring.d_T=3.03e-3 --case E-2_dT-1:controller.spring.E=201.88e9,controller.spring.d_T=2.97e-3 --case E+2_dT-1:controller.spring.E=210.12e9,controller.spring.d_T=2.97e-3 --case E-2_dT+1:controller.spring.E=201.88e9,controller.spring.d_T=3.03e-3 --case J_R_x0.5:plant.adjMotor.J=1.5e-6 --case J_R_x2:plant.adjMotor.J=6e-6 --case backlash_0.5deg:plant.adjGear.backlash=0.008726646259971648 --case sensor_0.05:plant.tauSensor.offset=0.05,plant.tauSensor.noise=0.05 --method local --max-evals 600 --suffix _robust --robust worst`")
RESULT_NOTE = (": stage 1 from the nominal-only gains scaled for the drive's apparent inertia (bench/robust_best.py derived_start, worst-case objective 2.171 %: the worst over the cases of the sum of the sine and random mean errors over 2 s) reached 1.240 % at evaluation 216 of 450 (nominal 0.546 / 0.661 %, sine / random); the objective weighs every case alike, so the case with the loosest bound (backlash, 1 %) drove it. Stage 2 started from stage 1's pick with the offset prior at 0.02 N.m (a one-factor scan showed the looser 0.1 N.m prior's early offset estimates costing the nominal random reference), 250 evaluations, best objective 1.169 %. The pick of stages 1 and 2 by issue 23's bounds (bench/robust_best.py select) was evaluation 465 (stage 2), ratio 1.17 (nominal 0.085 / 0.290 %); per case, worst ratio: nominal 1.16, E+2_dT+1 0.59, E-2_dT-1 1.17, E+2_dT-1 0.91, E-2_dT+1 0.50, J_R_x0.5 1.12, J_R_x2 0.80, backlash_0.5deg 1.11, sensor_0.05 0.51 (docs/controller.md 7.6). Stages 3 and 4 (the controller's model of the gear's backlash, docs/controller.md 7.8): the same cases with the backlash estimate on (--set controller.est.backlash=true), stage 3 from the stage 2 pick with est.backlashPrior 1 deg varied too (300 evaluations, 98 s), stage 4 from stage 3's pick by the bounds (its evaluation 45, worst ratio 1.14) with all 16 settings varied (600 evaluations, 216 s). The 2 s means are chaotic (a change of the clamp friction by 1e-9 of itself moves a row by up to a factor 2), so the 60 candidates of all four stages with the lowest worst ratio of error to issue 23's bound were re-run with clamp.f x (1 + k 1e-9), k = 0 .. 8, and ranked by the worst ratio of the median (bench/robust_rerank.py, bench/data/robust_rerank.json). The shipped point is its head: stage 4's evaluation 30 (1030 overall), median ratio 1.02, single-run ratio 1.04 (nominal 0.134 / 0.242 %); per case, worst ratio: nominal 0.97, E+2_dT+1 0.75, E-2_dT-1 1.04, E+2_dT-1 0.80, E-2_dT+1 1.01, J_R_x0.5 0.73, J_R_x2 0.60, backlash_0.5deg 0.65, sensor_0.05 0.73 (docs/controller.md 7.6).")

# The torque sensor (not in the paper): a strain-gauge flange of this size is specified to about +-0.05 N.m
# zero offset and a few hundredths of a N.m rms noise; issue 23's test case is 0.05 N.m offset + 0.05 rms.
SENSOR_UNCERTAINTY = {
    "plant.tauSensor.offset": {
        "dist": "normal", "std": 0.025,
        "note": "the joint torque sensor's zero offset, untared: +-0.05 N.m at 2 sigma (issue 23's case: 0.05 N.m); "
                "stiffnessEst estimates it (docs/controller.md 7.2)"},
    "plant.tauSensor.noise": {
        "dist": "uniform", "lo": 0.0, "hi": 0.05,
        "note": "rms of the sensor's noise, one sample per communication step: 0 .. 0.05 N.m (issue 23's case: "
                "0.05 N.m rms)"},
}

ISSUE_23_NOMINAL = {"sine": 0.0015, "random": 0.0025}  # issue 23, "Done when": nominal sine < 0.15 %, random < 0.25 %
WIRING = {"from": "plant.tau_J_meas", "to": "controller.tau_J"}
RECORD = ("plant.tau_J_meas", "controller.K_scale", "controller.est_offset", "controller.est_events")


def controller_note() -> str:
    return ("Controller: mode stiffnessEst (feed-forward of the reference motion and an online estimate of the "
            "stiffness scale, of the torque sensor's offset and of the gear's backlash from tau_J_meas, beyond the paper; "
            "docs/controller.md section 7), one configuration in rated_sine_best, rated_random_best and their "
            "_uncertain versions, written by bench/robust_best.py; tuned with " + TUNE_COMMAND + RESULT_NOTE)


SENSOR_NOTE = ("Joint torque sensor (not in the paper) between the reducer output and the spring module, read by "
               "mode stiffnessEst: plant.tau_J_meas (ideal by default: plant.tauSensor.offset = noise = 0) wired to "
               "controller.tau_J.")


def build(ref: str, uncertain: bool) -> dict:
    """rated_{ref} (the joint as built) with the configuration and the sensor wired; with `uncertain`, plus the
    [uncertainty] of rated_{ref}_uncertain (whose own plant is the torque-envelope drive: not taken) and the
    torque sensor's offset and noise."""
    data = tomllib.loads((SCEN / f"rated_{ref}.toml").read_text(encoding="utf-8"))
    name = f"rated_{ref}_best_uncertain" if uncertain else f"rated_{ref}_best"
    what = ("under the uncertainty of the joint as built and of its torque sensor: run with --monte-carlo N"
            if uncertain else "on the joint as built (electrical drive, encoders, 1 sample delay, torque sensor)")
    data["name"] = name
    data["description"] = (f"rated_{ref} with the robust controller configuration (stiffnessEst, tuned by "
                           f"vsj-cosim tune --robust) {what}")
    # its Gains note and its Fig. 22 note (measured on rated_*'s own run) do not describe this configuration
    notes = [n for n in data.get("notes", []) if not n.startswith(("Gains:", "Fig. 22"))]
    if uncertain:
        source = tomllib.loads((SCEN / f"rated_{ref}_uncertain.toml").read_text(encoding="utf-8"))
        data["uncertainty"] = {**source["uncertainty"], **SENSOR_UNCERTAINTY}
        notes = [UNCERTAIN_NOTE.format(name=name, ref=ref)] + notes
    data["notes"] = notes + [SENSOR_NOTE, controller_note()]
    data["record"] = list(data["record"]) + [r for r in RECORD if r not in data["record"]]
    data["connections"] = list(data["connections"]) + [WIRING]
    data["instances"]["controller"]["parameters"].update(CONTROLLER)
    metric = data["metrics"][0]
    if uncertain:  # issue 23 bounds the Monte Carlo p95 of the mean error, not each sample's
        metric["note"] = (f"the paper reports only the mean error (< 5 %); issue 23 bounds the p95 over "
                          f"`--monte-carlo 24` at < 1 %; a sample's bound is rated_{ref}'s")
    else:
        metric["bound"] = {"mean": ISSUE_23_NOMINAL[ref]}
        metric["note"] = (f"the paper reports only the mean error (< 5 %); issue 23's bound for the robust "
                          f"configuration on the nominal joint as built: < {100 * ISSUE_23_NOMINAL[ref]:g} % ({ref})")
    return data


UNCERTAIN_NOTE = ("Monte Carlo over [uncertainty] (`vsj-cosim run {name} --monte-carlo N --seed S`): the section of "
                  "rated_{ref}_uncertain (each entry's note says why its spread) plus the torque sensor's offset and "
                  "noise, on the joint of rated_{ref} (the electrical drive; rated_{ref}_uncertain itself runs the "
                  "torque-envelope drive, on which its armature inductance and current-loop entries change nothing); "
                  "the controller keeps its nominal model.")


def files() -> dict[Path, str]:
    head = ("# Written by bench/robust_best.py from scenarios/rated_{ref}.toml{more}: the robust controller "
            "configuration of\n# issue 23 (one configuration in rated_*_best and rated_*_best_uncertain; "
            "docs/controller.md 7.6). Do not edit by hand.\n")
    out = {}
    for ref in ("sine", "random"):
        for uncertain in (False, True):
            data = build(ref, uncertain)
            more = f" and rated_{ref}_uncertain.toml's [uncertainty]" if uncertain else ""
            out[SCEN / f"{data['name']}.toml"] = head.format(ref=ref, more=more) + tomli_w.dumps(data)
    return out


# Issue 23's bound on the mean error for each named case of TUNE_COMMAND and each reference ("Done when").
CASE_BOUNDS: dict[str, dict[str, float]] = {
    "nominal": ISSUE_23_NOMINAL,
    **{c: {"sine": 0.005, "random": 0.005} for c in ("E+2_dT+1", "E-2_dT-1", "E+2_dT-1", "E-2_dT+1", "J_R_x0.5", "J_R_x2")},
    "backlash_0.5deg": {"sine": 0.01, "random": 0.01},
    "sensor_0.05": {"sine": 0.01, "random": 0.01},
}


def bound_ratios(cases: dict[str, dict]) -> dict[str, float]:
    """Each case's largest error over its bound (both references) from one evaluation's record in history.json."""
    out = {}
    for name, case in cases.items():
        terms = case["terms"]
        # a case named NAME_jK is NAME with the clamp friction jittered (stage 5, bench/robust_rerank.py)
        out[name] = max(terms[label] / bound for ref, bound in CASE_BOUNDS[re.sub(r"_j\d+$", "", name)].items()
                        for label in terms if f"rated_{ref}_best" in label)
    return out


def select(history: dict) -> dict:
    """The candidate of a --robust worst tuning's history whose worst ratio of error to issue 23's bound is lowest.
    The tuning's own objective, the worst case of the sum of the two means, weighs every case alike, so it is
    driven by the case with the loosest bound (backlash, 1 %); the bounds differ by case (0.15 .. 1 %), so the
    shipped point is picked from the same candidates by the bounds themselves."""
    return ranked(history)[0]


def worst_ratio(row: dict) -> float:
    """A history row's largest ratio of error to issue 23's bound over its cases and references."""
    return max(bound_ratios(row["cases"]).values())


def ranked(history: dict) -> list[dict]:
    """The history's candidates that ran every case to the end, lowest worst_ratio first."""
    rows = [r for r in history["history"] if not r["error"] and r.get("cases")
            and all(math.isfinite(c["objective"]) for c in r["cases"].values())]
    return sorted(rows, key=worst_ratio)


RERANK = ROOT / "bench" / "data" / "robust_rerank.json"


def pick(rerank: dict) -> dict:
    """The shipped point: the head of bench/robust_rerank.py's ranking, the candidate whose worst ratio of the
    median over runs no measurement could tell apart (clamp.f x (1 + k 1e-9)) to issue 23's bound is lowest. A
    single 2 s run per case is chaotic at the factor-2 level, so select()'s best of 1600 single runs is in part a
    lucky draw; the ranking re-runs select()'s best candidates and keeps the one that is good in the median."""
    return rerank["ranking"][0]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a shipped file differs from what would be written")
    ap.add_argument("--select", type=Path, metavar="HISTORY",
                    help="print the candidate of a tuning's history.json that select() picks, and its ratios; no file written")
    ap.add_argument("--rerank", action="store_true",
                    help="print the shipped point by bench/data/robust_rerank.json (pick) and its median ratios")
    args = ap.parse_args()
    if args.rerank:
        row = pick(json.loads(RERANK.read_text()))
        print(f"evaluation {row['eval']} (stage {row['stage']}), worst median ratio {row['median_ratio']:.3g}: "
              + ", ".join(f"{k} {v:.3g}" for k, v in row["ratios"].items()))
        print(json.dumps({k.removeprefix("controller."): v for k, v in row["params"].items()}, indent=1))
        return 0
    if args.select:
        row = select(json.loads(args.select.read_text()))
        print(f"evaluation {row['eval']}: " + ", ".join(f"{k} {v:.3g}" for k, v in bound_ratios(row["cases"]).items()))
        print(json.dumps({k.removeprefix("controller."): v for k, v in row["params"].items()}, indent=1))
        return 0
    stale = []
    for path, text in files().items():
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(path.name)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print("stale (run bench/robust_best.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
