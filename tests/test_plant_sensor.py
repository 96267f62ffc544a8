"""The joint torque sensor (tau_J_meas; docs/model.md section 2b): a first-order lag of tauSensor.bandwidth at
the communication points, an offset, seeded white noise (one sample per step, a function of (seed, step)
only) and a resolution. With the defaults tau_J_meas is tau_J exactly.

Statistics are checked on N samples of a joint at rest under a constant load (tau_J constant to the
solver's tolerance), with bounds from the sample size: the sample mean of the noise within 4 sigma /
sqrt(N) of the offset, the sample rms within 4 sigma / sqrt(2 N) of sigma, the lag-1 autocorrelation within
4 / sqrt(N) of 0 (white), each a 4-standard-error bound (a false failure once in ~16000 runs; the seed
is fixed, so the test is deterministic)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import plant_oracle as o
from plant_driver import PlantFactory

THETA0 = math.radians(150)
LOAD = 2.0
N = 4000
DT = 1e-3


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


def at_rest(factory: PlantFactory, n: int = N, dt: float = DT, **sensor) -> tuple[np.ndarray, np.ndarray]:
    """(tau_J, tau_J_meas) over n steps of a joint at rest carrying LOAD."""
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=THETA0, phi_1_start=o.deflection_for_torque(LOAD, o.length(THETA0)),
                         tau_L=LOAD, tau_M=LOAD / (o.P.N * o.P.eta), solver__tolerance=1e-10, **sensor)
        tau, meas = [plant.get("tau_J")], [plant.get("tau_J_meas")]
        for k in range(n):
            plant.fmu.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
            tau.append(plant.get("tau_J"))
            meas.append(plant.get("tau_J_meas"))
    finally:
        plant.close()
    return np.array(tau), np.array(meas)


def test_the_default_sensor_is_ideal(factory):
    tau, meas = at_rest(factory, n=50)
    assert np.array_equal(tau, meas)


def test_offset_and_noise_statistics(factory):
    offset, sigma = 0.05, 0.05
    tau, meas = at_rest(factory, tauSensor__offset=offset, tauSensor__noise=sigma, tauSensor__seed=11)
    assert np.ptp(tau) < 1e-6 * sigma  # the joint is at rest: what varies is the sensor
    e = meas - tau
    n = len(e)
    assert abs(np.mean(e) - offset) <= 4 * sigma / math.sqrt(n)
    assert abs(np.std(e) - sigma) <= 4 * sigma / math.sqrt(2 * n)
    d = e - np.mean(e)
    assert abs(np.sum(d[1:] * d[:-1]) / np.sum(d * d)) <= 4 / math.sqrt(n)
    # Gaussian: the fraction beyond 2 sigma is 4.55 %, its standard error sqrt(p (1 - p) / n)
    p = 0.0455
    assert abs(np.mean(np.abs(d) > 2 * sigma) - p) <= 4 * math.sqrt(p * (1 - p) / n)


def test_noise_is_reproducible_and_seeded(factory):
    sensor = dict(tauSensor__noise=0.05)
    a, b = (at_rest(factory, n=200, tauSensor__seed=3, **sensor)[1] for _ in range(2))
    c = at_rest(factory, n=200, tauSensor__seed=4, **sensor)[1]
    assert np.array_equal(a, b)
    assert not np.any(a == c)


def test_restored_state_continues_the_same_noise(factory):
    """getFMUstate after 100 steps, 100 more, setFMUstate, the same 100 again: bit for bit."""
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=THETA0, tau_L=LOAD, tau_M=0.64, tauSensor__noise=0.05, tauSensor__bandwidth=200.0)
        for k in range(100):
            plant.fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
        state = plant.fmu.getFMUstate()
        first = []
        for k in range(100, 200):
            plant.fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            first.append(plant.get("tau_J_meas"))
        plant.fmu.setFMUstate(state)
        again = []
        for k in range(100, 200):
            plant.fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            again.append(plant.get("tau_J_meas"))
        plant.fmu.freeFMUstate(state)
    finally:
        plant.close()
    assert first == again and len(set(first)) == len(first)


def test_bandwidth_is_a_first_order_lag(factory):
    """A load step on the joint at rest: tau_J_meas is the documented recursion y_k = y_(k-1) + a (tau_J,k -
    y_(k-1)), a = 1 - exp(-2 pi f h), on the recorded tau_J (to rounding), starting settled; and its DC
    gain is 1 (after 10 time constants of a constant torque, within e^-10 of it)."""
    f_b, h = 20.0, 1e-3
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=THETA0, tau_L=0.0, tau_M=0.0, tauSensor__bandwidth=f_b, solver__tolerance=1e-10)
        tau, meas = [plant.get("tau_J")], [plant.get("tau_J_meas")]
        plant.set(tau_L=LOAD, tau_M=LOAD / (o.P.N * o.P.eta))
        for k in range(400):
            plant.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            tau.append(plant.get("tau_J"))
            meas.append(plant.get("tau_J_meas"))
    finally:
        plant.close()
    tau, meas = np.array(tau), np.array(meas)
    a = 1 - math.exp(-2 * math.pi * f_b * h)
    y = [tau[0]]
    for u in tau[1:]:
        y.append(y[-1] + a * (u - y[-1]))
    assert np.max(np.abs(meas - np.array(y))) <= 1e-12 * LOAD
    assert np.ptp(tau) > 0.5 * LOAD  # the joint did take up the load
    assert np.max(np.abs(meas - tau)) > 0.1 * LOAD  # and the sensor lagged behind it


def test_resolution_rounds_the_reading(factory):
    q = 0.01
    tau, meas = at_rest(factory, n=100, tauSensor__resolution=q, tauSensor__noise=0.03)
    assert np.allclose(meas / q, np.round(meas / q), rtol=0, atol=1e-9)
    assert len(np.unique(meas)) > 3
