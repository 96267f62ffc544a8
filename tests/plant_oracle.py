"""Independent scipy model of the SCM-VSJ plant, written from the project's MODEL_NOTES (docs/model.md) (not from
model.c), used as the oracle of the plant tests.

Differences in formulation from the FMU on purpose, so that a shared mistake is unlikely: the
states are the absolute angles theta_1, theta_2 (not psi), no energy states, the stick/slip and
stop logic is a plain mode loop over scipy's solve_ivp (DOP853, rtol 1e-12) with terminal events,
and the deflection stop (a project addition, docs/model.md) is written from its documented law.
SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Params:
    """MODEL_NOTES parameter table (paper Tables 1, 2, 5)."""
    E: float = 206e9
    d_T: float = 3e-3
    L: float = 51e-3
    d: float = 8e-3
    L0: float = 5e-3
    L1: float = 14e-3
    L2: float = 34e-3
    L3: float = 12e-3
    theta_min: float = 120 * DEG
    theta_max: float = 190 * DEG
    psi_max: float = 8 * DEG
    J_M: float = 3.1e-4
    B_M: float = 7.4e-3
    N: float = 50.0
    eta: float = 0.8
    B: float = 0.095
    J_2: float = 0.071
    B_2: float = 0.08
    J_R: float = 3e-6
    B_R: float = 7.4e-5
    N_R: float = 19.0
    eta_R: float = 0.8
    f: float = 0.1
    stop_c: float = 1e5   # deflection stop contact stiffness (project addition, not in the paper)
    stop_d: float = 100.0  # and damping

    @property
    def C(self) -> float:
        return 3.0 * self.E * math.pi * self.d_T ** 4 * (self.L + self.d / 2) ** 2 / 8.0


P = Params()


# ---------------------------------------------------------------- static model (Eqs. 20-29)

def length(theta_R: float, p: Params = P) -> float:
    """Eq. 27: l = L + d/2 - L0 - L4 with L4 = L1 sin(theta_R) + L2 cos(asin((L3 - L1 cos theta_R)/L2))."""
    theta_L = np.arcsin((p.L3 - p.L1 * np.cos(theta_R)) / p.L2)
    return p.L + p.d / 2 - p.L0 - (p.L1 * np.sin(theta_R) + p.L2 * np.cos(theta_L))


def compliance_denominator(l: float, p: Params = P) -> float:
    """Corrected denominator l^3 + 3 L l^2 (the paper prints l^3 + 3 L^2)."""
    return l ** 3 + 3 * p.L * l ** 2


def stiffness(l: float, psi: float = 0.0, p: Params = P) -> float:
    """Eq. 22, corrected: K = C cos(psi) / (l^3 + 3 L l^2)."""
    return p.C * np.cos(psi) / compliance_denominator(l, p)


def spring_torque(l: float, psi: float, p: Params = P) -> float:
    """Eq. 20, corrected: T = C sin(psi) / (l^3 + 3 L l^2)."""
    return p.C * np.sin(psi) / compliance_denominator(l, p)


def spring_energy(l: float, psi: float, p: Params = P) -> float:
    """Integral of Eq. 20 over psi: C (1 - cos psi) / (l^3 + 3 L l^2)."""
    return p.C * 2.0 * np.sin(0.5 * psi) ** 2 / compliance_denominator(l, p)


def clamp_force(T: float, l: float, p: Params = P) -> float:
    """Eq. 28: F_B = |T| (2L + l) / (2 (L + d/2) (L - l))."""
    return abs(T) * (2 * p.L + l) / (2 * (p.L + p.d / 2) * (p.L - l))


def friction_moment(T: float, l: float, p: Params = P) -> float:
    """Eq. 29: T_f = f F_B L3 (one clamp)."""
    return p.f * clamp_force(T, l, p) * p.L3


def angle_for_length(l: float, p: Params = P) -> float:
    return brentq(lambda th: length(th, p) - l, p.theta_min - 5 * DEG, p.theta_max + 5 * DEG, xtol=1e-15)


def length_for_stiffness(K: float, psi: float = 0.0, p: Params = P) -> float:
    """Spring length l with stiffness(l, psi) = K (Eq. 22 inverted numerically)."""
    return brentq(lambda x: stiffness(x, psi, p) - K, 1e-4, 0.05, xtol=1e-16)


def angle_for_stiffness(K: float, p: Params = P) -> float:
    """Crank angle of stiffness K at psi = 0 (Eqs. 22 and 27 inverted numerically)."""
    return angle_for_length(length_for_stiffness(K, 0.0, p), p)


def deflection_for_torque(T: float, l: float, p: Params = P) -> float:
    """psi with spring_torque(l, psi) = T (the static equilibrium of a joint torque T)."""
    return math.asin(T * compliance_denominator(l, p) / p.C)


# ---------------------------------------------------------------- linearized joint (crank held)

def joint_modes(K: float, p: Params = P) -> np.ndarray:
    """Eigenvalues of Eq. 30 with the linear spring K psi: states theta_M, w_M, theta_2, w_2."""
    N, eta = p.N, p.eta
    # J_M w_M' = -B_M w_M - (K psi + B psi')/(N eta), psi = theta_M/N - theta_2
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0] = -K / (N * N * eta * p.J_M)
    A[1, 1] = (-p.B_M - p.B / (N * N * eta)) / p.J_M
    A[1, 2] = K / (N * eta * p.J_M)
    A[1, 3] = p.B / (N * eta * p.J_M)
    A[2, 3] = 1.0
    A[3, 0] = K / (N * p.J_2)
    A[3, 1] = p.B / (N * p.J_2)
    A[3, 2] = -K / p.J_2
    A[3, 3] = (-p.B - p.B_2) / p.J_2
    return np.linalg.eigvals(A)


def steady_output_speed(tau_M: float, tau_L: float, p: Params = P) -> float:
    """Constant-speed solution: N eta (tau_M - B_M N w) = B_2 w + tau_L."""
    return (p.N * p.eta * tau_M - tau_L) / (p.N * p.eta * p.B_M * p.N + p.B_2)


# ---------------------------------------------------------------- dynamics (Eq. 30, MODEL_NOTES)

@dataclass(frozen=True)
class Inputs:
    tau_M: float = 0.0
    tau_L: float = 0.0
    tau_R: float = 0.0  # adjustment motor torque incl. the disturbance


# state: theta_1, w_1, theta_2, w_2, theta_R, w_R
def joint_torque(y: np.ndarray, p: Params) -> float:
    """Spring bar plus module damping, T + B psi': the torque that presses the clamps."""
    l = length(y[4], p)
    return spring_torque(l, y[0] - y[2], p) + p.B * (y[1] - y[3])


def deflection_stop_torque(y: np.ndarray, side: int, p: Params) -> float:
    """Elastic baffle (project addition, docs/model.md): in contact on `side` (+1/-1) it pushes
    with max(0, c pen + d pen'), pen = side psi - psi_max; it never pulls."""
    if side == 0:
        return 0.0
    pen, pen_rate = side * (y[0] - y[2]) - p.psi_max, side * (y[1] - y[3])
    return side * max(0.0, p.stop_c * pen + p.stop_d * pen_rate)


def crank_friction_at_motor(y: np.ndarray, p: Params) -> float:
    """2 T_f / (N_R eta_R): the clamp friction of both clamps seen at the adjustment motor."""
    return 2 * friction_moment(joint_torque(y, p), length(y[4], p), p) / (p.N_R * p.eta_R)


def derivatives(y: np.ndarray, u: Inputs, mode: int, p: Params, side: int = 0) -> np.ndarray:
    T_1 = joint_torque(y, p) + deflection_stop_torque(y, side, p)
    dy = np.empty(6)
    dy[0] = y[1]
    dy[1] = (u.tau_M - p.B_M * p.N * y[1] - T_1 / (p.N * p.eta)) / (p.J_M * p.N)
    dy[2] = y[3]
    dy[3] = (T_1 - p.B_2 * y[3] - u.tau_L) / p.J_2
    if mode == 0:
        dy[4] = dy[5] = 0.0
    else:
        friction = crank_friction_at_motor(y, p)
        dy[4] = y[5]
        dy[5] = (u.tau_R - p.B_R * p.N_R * y[5] - mode * friction) / (p.J_R * p.N_R)
    return dy


@dataclass
class Trajectory:
    t: np.ndarray
    y: np.ndarray  # shape (6, len(t))
    events: list[tuple[float, str]]


def _event(fun, direction: int):
    fun.terminal, fun.direction = True, direction
    return fun


class CrankModel:
    """Eq. 30 as a hybrid system. Crank: mode +1/-1 sliding, 0 held (stiction or an end stop).
    Deflection stop: side 0 free, +1/-1 in contact. Each mode change is a terminal solve_ivp event
    (direction-filtered, so that a restart on the event surface does not fire it again)."""

    def __init__(self, p: Params = P, rtol: float = 1e-12, atol: float = 1e-14, method: str = "DOP853") -> None:
        self.p, self.rtol, self.atol, self.method = p, rtol, atol, method

    def _mode_after_rest(self, y: np.ndarray, u: Inputs, at_stop: int) -> int:
        fric = crank_friction_at_motor(y, self.p)
        if u.tau_R > fric and at_stop <= 0:
            return 1
        if u.tau_R < -fric and at_stop >= 0:
            return -1
        return 0

    def _events(self, u: Inputs, mode: int, at_stop: int, side: int) -> dict[str, object]:
        p = self.p
        evs = {}
        if mode == 0:
            if at_stop <= 0:
                evs["breakaway +"] = _event(lambda _t, z: crank_friction_at_motor(z, p) - u.tau_R, -1)
            if at_stop >= 0:
                evs["breakaway -"] = _event(lambda _t, z: crank_friction_at_motor(z, p) + u.tau_R, -1)
        else:
            evs["rest"] = _event(lambda _t, z: mode * z[5], -1)
            evs["stop"] = _event(lambda _t, z: (p.theta_max - z[4]) if mode > 0 else (z[4] - p.theta_min), -1)
        if side == 0:
            evs["contact +"] = _event(lambda _t, z: (z[0] - z[2]) - p.psi_max, 1)
            evs["contact -"] = _event(lambda _t, z: -(z[0] - z[2]) - p.psi_max, 1)
        else:
            evs["release"] = _event(lambda _t, z: side * (z[0] - z[2]) - p.psi_max, -1)
        return evs

    def simulate(self, y0: np.ndarray, u: Inputs, t_eval: np.ndarray) -> Trajectory:
        p = self.p
        y = np.array(y0, dtype=float)
        at_stop = 1 if y[4] >= p.theta_max else (-1 if y[4] <= p.theta_min else 0)
        mode = int(np.sign(y[5])) if y[5] != 0 else self._mode_after_rest(y, u, at_stop)
        psi0 = y[0] - y[2]
        side = 1 if psi0 > p.psi_max else (-1 if psi0 < -p.psi_max else 0)
        t, t_end = float(t_eval[0]), float(t_eval[-1])
        ts, ys, events = [t_eval[:1]], [y[:, None]], []
        while t < t_end:
            evs = self._events(u, mode, at_stop, side)
            names = list(evs)
            sol = solve_ivp(lambda _t, z: derivatives(z, u, mode, p, side), (t, t_end), y, method=self.method,
                            rtol=self.rtol, atol=self.atol, events=list(evs.values()), t_eval=t_eval[t_eval > t])
            if not sol.success:
                raise RuntimeError(sol.message)
            fired = [i for i, te in enumerate(sol.t_events) if len(te)]
            if not fired:
                ts.append(sol.t)
                ys.append(sol.y)
                break
            i = min(fired, key=lambda k: sol.t_events[k][0])
            t_ev, y, name = float(sol.t_events[i][0]), sol.y_events[i][0].copy(), names[i]
            keep = sol.t < t_ev
            ts.append(sol.t[keep])
            ys.append(sol.y[:, keep])
            events.append((t_ev, name))
            if name == "rest":
                y[5] = 0.0
                mode = self._mode_after_rest(y, u, at_stop)
            elif name == "stop":
                y[4] = p.theta_max if mode > 0 else p.theta_min
                y[5] = 0.0
                at_stop, mode = mode, 0
            elif name.startswith("breakaway"):
                mode, at_stop = (1 if name == "breakaway +" else -1), 0
            elif name.startswith("contact"):
                side = 1 if name == "contact +" else -1
            else:
                side = 0
            t = t_ev
        return Trajectory(np.concatenate(ts), np.concatenate(ys, axis=1), events)


def initial_state(theta_R: float, psi: float = 0.0, w: float = 0.0) -> np.ndarray:
    return np.array([psi, w, 0.0, w, theta_R, 0.0])


def with_params(**changes: float) -> Params:
    return replace(P, **changes)
