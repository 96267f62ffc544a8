"""Independent scipy model of the SCM-VSJ plant, written from the project's MODEL_NOTES (docs/model.md) (not from
model.c), used as the oracle of the plant tests.

Differences in formulation from the FMU on purpose, so that a shared mistake is unlikely: the
states are the absolute angles theta_1, theta_2 (not psi), no energy states, the stick/slip and
stop logic is a plain mode loop over scipy's solve_ivp (DOP853, rtol 1e-12) with terminal events,
and the deflection stop (a project addition, docs/model.md) is written from its documented law.
The adjustment train's additions of docs/model.md (rated DC motor envelope, gearbox backlash with an
inertia-free crank, gearbox no-load friction, static/Stribeck clamp friction, the kinematic lever)
are written from their documented equations too: the motor angle is a state of its own (not the
play), the lever dl/dtheta_R is a complex-step derivative of Eq. 27 (not its closed form) and the
envelope is np.clip of the two limit lines (its kinks are left to DOP853's error control).
The electrical drive (docs/model.md section 2a) is written from its documented equations: the
armature current and the PI integrator are states 7 and 8 (electrical drive only), the motor constants are derived here from the torque-speed line and the supply,
the voltage saturation is np.clip (again left to the error control).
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
    # adjustment train (docs/model.md; the defaults are the paper's idealised model)
    drive: str = "ideal"          # or "rated": DC motor envelope; or "electrical": armature + current loop
    tau_rated: float = 0.2        # Table 1, N.m
    rating_at: str = "motor"      # or "gearbox": the motor shaft sees tau_rated / (N_R eta_R) at N_R x the speeds
    w_rated: float = 395 * math.pi / 30   # Table 1, speed before the gearbox, rad/s
    w_noload: float = 465 * math.pi / 30  # project assumption: rated speed at 85 % of no-load
    current_limit: float = 1.0    # tau_max = current_limit * rated torque at the motor shaft
    backlash: float = 0.0         # total dead band at the crank, rad
    tau_gear0: float = 0.0        # gearbox no-load Coulomb torque at the motor shaft
    lever: str = "kinematic"      # |dl/dtheta_R| (the FMU's default, virtual work), or "L3" (Eq. 29)
    static_ratio: float = 1.0     # f_s / f
    w_stribeck: float = 0.1       # rad/s at the crank
    spring_reaction: bool = True  # the bent bar's reaction -dU/dtheta_R on the crank (False: Eq. 30 as printed)
    # electrical drive (project assumptions, docs/model.md section 2a): supply, inductance, loop bandwidth;
    # k, R, i_max of None are derived from the torque-speed line through the rating
    V: float = 12.0
    L_a: float = 5e-4
    f_c: float = 1000.0
    k_t: float | None = None
    R_a: float | None = None
    i_max: float | None = None

    @property
    def tau_motor_rated(self) -> float:
        return self.tau_rated if self.rating_at == "motor" else self.tau_rated / (self.N_R * self.eta_R)

    @property
    def w_noload_shaft(self) -> float:
        """No-load speed at the motor shaft: w_noload there, or N_R times it if the rating is the gearbox output's."""
        return self.w_noload * (1.0 if self.rating_at == "motor" else self.N_R)

    @property
    def k(self) -> float:
        """Torque constant: at full voltage the no-load speed is V / k."""
        return self.k_t if self.k_t is not None else self.V / self.w_noload_shaft

    @property
    def R(self) -> float:
        """Armature resistance: at full voltage the stall torque is k V / R."""
        return self.R_a if self.R_a is not None else self.k * self.V / self.tau_stall

    @property
    def current_max(self) -> float:
        return self.i_max if self.i_max is not None else self.tau_max / self.k

    @property
    def tau_max(self) -> float:
        return self.current_limit * self.tau_motor_rated

    @property
    def tau_stall(self) -> float:
        """Stall torque of the straight torque-speed line through (w_rated, rated torque) and (w_noload, 0)."""
        return self.tau_motor_rated * self.w_noload / (self.w_noload - self.w_rated)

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


def length_slope(theta_R: float, p: Params = P) -> float:
    """dl/dtheta_R by a complex-step derivative of Eq. 27 (exact to rounding, no closed form needed)."""
    h = 1e-30
    return float(np.imag(length(complex(theta_R, h), p)) / h)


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
    tau_R: float = 0.0  # adjustment motor torque command (ideal, rated: the disturbance may be added here)
    tau_R_dist: float = 0.0  # disturbance torque at the motor shaft


# state: theta_1, w_1, theta_2, w_2, theta_R (crank), w_R (motor speed / N_R), theta_m (motor angle / N_R)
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


def clamp_coefficient(y: np.ndarray, moving: bool, p: Params) -> float:
    """Static coefficient f_s = static_ratio f at rest; sliding, f + (f_s - f) exp(-(w_R/w_stribeck)^2)."""
    f_s = p.f * p.static_ratio
    if not moving:
        return f_s
    return p.f + (f_s - p.f) * math.exp(-(y[5] / p.w_stribeck) ** 2)


def crank_friction_at_motor(y: np.ndarray, p: Params, moving: bool = True) -> float:
    """2 T_f / (N_R eta_R): the clamp friction of both clamps seen at the adjustment motor, with
    T_f = f F_B * lever (lever L3, Eq. 29, or |dl/dtheta_R|)."""
    l = length(y[4], p)
    lever = p.L3 if p.lever == "L3" else abs(length_slope(y[4], p))
    T_f = clamp_coefficient(y, moving, p) * clamp_force(joint_torque(y, p), l, p) * lever
    return 2 * T_f / (p.N_R * p.eta_R)


def bar_reaction(y: np.ndarray, p: Params) -> float:
    """The bent bar's torque on the crank, -dU/dtheta_R at constant psi: a complex-step derivative of
    the spring energy through Eq. 27 (not the FMU's dU/dl times dl/dtheta_R in closed form)."""
    if not p.spring_reaction:
        return 0.0
    h = 1e-30
    return -float(np.imag(spring_energy(length(complex(y[4], h), p), y[0] - y[2], p)) / h)


def reaction_at_motor(y: np.ndarray, direction: int, p: Params) -> float:
    """The reaction seen at the motor moving in `direction`: the gearbox's efficiency against the power
    flow (divide where the motor works against it, multiply where the bar back-drives the motor)."""
    r = bar_reaction(y, p)
    return r * p.eta_R / p.N_R if r * direction > 0 else r / (p.N_R * p.eta_R)


def drive_envelope(w_motor: float, p: Params) -> tuple[float, float]:
    """(lowest, highest) torque of the rated drive at motor shaft speed w_motor: the current limit
    +-tau_max and the back-EMF lines tau_stall (1 -+ w/w_noload) of full +-voltage."""
    hi = min(p.tau_max, p.tau_stall * (1 - w_motor / p.w_noload_shaft))
    lo = -min(p.tau_max, p.tau_stall * (1 + w_motor / p.w_noload_shaft))
    return lo, hi


def current_loop(y: np.ndarray, u: Inputs, p: Params) -> tuple[float, float, float]:
    """The driver of the electrical drive: (current error, terminal voltage, PI output before the clip).
    i_ref = tau_R / k within +-i_max; PI with Kp = 2 pi f_c L, Ki = 2 pi f_c R (cancelling R / L)."""
    wc = 2 * math.pi * p.f_c
    error = float(np.clip(u.tau_R / p.k, -p.current_max, p.current_max)) - y[7]
    v_u = wc * p.L_a * error + y[8]
    return error, float(np.clip(v_u, -p.V, p.V)), v_u


def motor_torque(y: np.ndarray, u: Inputs, p: Params) -> float:
    """The torque at the motor shaft: the command (ideal), clipped to the envelope (rated), or the
    armature's k i plus the shaft disturbance (electrical)."""
    if p.drive == "ideal":
        return u.tau_R + u.tau_R_dist
    if p.drive == "electrical":
        return p.k * y[7] + u.tau_R_dist
    lo, hi = drive_envelope(p.N_R * y[5], p)
    return float(np.clip(u.tau_R + u.tau_R_dist, lo, hi))


def derivatives(y: np.ndarray, u: Inputs, mode: int, p: Params, side: int = 0, engaged: bool = True) -> np.ndarray:
    """mode: motion of the motor (+1/-1/0); engaged: the motor drives the crank (always without backlash)."""
    T_1 = joint_torque(y, p) + deflection_stop_torque(y, side, p)
    dy = np.zeros(len(y))
    dy[0] = y[1]
    dy[1] = (u.tau_M - p.B_M * p.N * y[1] - T_1 / (p.N * p.eta)) / (p.J_M * p.N)
    dy[2] = y[3]
    dy[3] = (T_1 - p.B_2 * y[3] - u.tau_L) / p.J_2
    if mode != 0:
        friction = p.tau_gear0 + (crank_friction_at_motor(y, p) if engaged else 0.0)
        reaction = reaction_at_motor(y, mode, p) if engaged else 0.0
        dy[6] = y[5]
        dy[4] = y[5] if engaged else 0.0
        dy[5] = (motor_torque(y, u, p) + reaction - p.B_R * p.N_R * y[5] - mode * friction) / (p.J_R * p.N_R)
    if p.drive == "electrical":
        error, v, v_u = current_loop(y, u, p)
        wc = 2 * math.pi * p.f_c
        # armature L di/dt = v - R i - k w (w = 0 while held); back-calculation anti-windup with Tt = L / R
        dy[7] = (v - p.R * y[7] - p.k * p.N_R * y[5]) / p.L_a
        dy[8] = wc * p.R * error + (v - v_u) * p.R / p.L_a
    return dy


@dataclass
class Modes:
    """The hybrid state. mode: motion of the adjustment motor, +1/-1 sliding, 0 held (stiction or an
    end stop); at_stop: the crank rests against its lower/upper stop (-1/+1); side: deflection stop
    contact (-1/+1, 0 free); contact: with backlash, the side of the play the motor touches the crank
    on (0: inside the play)."""
    mode: int = 0
    at_stop: int = 0
    side: int = 0
    contact: int = 0


@dataclass
class Trajectory:
    t: np.ndarray
    y: np.ndarray  # shape (7, len(t)): theta_1, w_1, theta_2, w_2, theta_R, w_R, theta_m; electrical drive: + i, z
    events: list[tuple[float, str]]
    modes: Modes | None = None


def _event(fun, direction: int):
    fun.terminal, fun.direction = True, direction
    return fun


def stiff_safe_method(p: Params) -> str:
    """The solve_ivp method for these parameters. The rated drive's voltage-limited motor has a mechanical
    time constant of about 0.1 ms near its no-load speed: stiff for an explicit method, whose step control
    then jitters around that equilibrium (4e-8 rad/s in w_R with DOP853 at rtol 1e-13) and whose crank angle
    drifts with it (3e-9 rad over 0.3 s, depending on the scipy version). Radau is implicit and stays on the
    equilibrium; the ideal drive is not stiff and DOP853 is the more accurate there."""
    return "Radau" if p.drive == "rated" else "DOP853"


class CrankModel:
    """Eq. 30 as a hybrid system (see Modes). Each mode change is a terminal solve_ivp event
    (direction-filtered, so that a restart on the event surface does not fire it again)."""

    def __init__(self, p: Params = P, rtol: float = 1e-12, atol: float = 1e-14, method: str | None = None) -> None:
        self.p, self.rtol, self.atol = p, rtol, atol
        self.method = method or stiff_safe_method(p)

    def _engaged(self, m: Modes, direction: int) -> bool:
        """Motion of the motor in `direction` moves the crank: always without backlash."""
        return self.p.backlash == 0.0 or m.contact == direction

    def _threshold(self, y: np.ndarray, m: Modes, direction: int) -> float:
        """Static friction against starting in `direction` (at the motor shaft)."""
        clamp = crank_friction_at_motor(y, self.p, moving=False) if self._engaged(m, direction) else 0.0
        return self.p.tau_gear0 + clamp

    def _pull(self, y: np.ndarray, u: Inputs, m: Modes, direction: int) -> float:
        """Drive plus the bar's reaction (where the gear pushes the crank) for a start in `direction`."""
        reaction = reaction_at_motor(y, direction, self.p) if self._engaged(m, direction) else 0.0
        return motor_torque(y, u, self.p) + reaction

    def _blocked(self, m: Modes, direction: int) -> bool:
        return m.at_stop == direction and self._engaged(m, direction)

    def _start(self, y: np.ndarray, u: Inputs, m: Modes) -> None:
        """A motor at rest starts to slide when the drive beats the static friction (not into a stop)."""
        for direction in (1, -1):
            if direction * self._pull(y, u, m, direction) > self._threshold(y, m, direction) and \
                    not self._blocked(m, direction):
                if self._engaged(m, direction):
                    m.at_stop = 0
                else:
                    m.contact = 0
                m.mode = direction
                return
        m.mode = 0

    def _events(self, u: Inputs, m: Modes) -> dict[str, object]:
        p = self.p
        evs = {}
        mode = m.mode
        if mode == 0:
            frozen = Modes(**vars(m))
            if not self._blocked(m, 1):
                evs["breakaway +"] = _event(lambda _t, z: self._threshold(z, frozen, 1) - self._pull(z, u, frozen, 1),
                                            -1)
            if not self._blocked(m, -1):
                evs["breakaway -"] = _event(lambda _t, z: self._threshold(z, frozen, -1) + self._pull(z, u, frozen, -1),
                                            -1)
        else:
            # A motor that has just started from rest begins on this event's surface: the offset keeps
            # solve_ivp's root finder from returning the start itself when the motor stops again
            # within the first step (a stick-slip micro-slide).
            evs["rest"] = _event(lambda _t, z: mode * z[5] + 1e-300, -1)
            if self._engaged(m, mode):
                evs["stop"] = _event(lambda _t, z: (p.theta_max - z[4]) if mode > 0 else (z[4] - p.theta_min), -1)
            else:
                evs["engage"] = _event(lambda _t, z: p.backlash / 2 - mode * (z[6] - z[4]), -1)
        side = m.side
        if side == 0:
            evs["contact +"] = _event(lambda _t, z: (z[0] - z[2]) - p.psi_max, 1)
            evs["contact -"] = _event(lambda _t, z: -(z[0] - z[2]) - p.psi_max, 1)
        else:
            evs["release"] = _event(lambda _t, z: side * (z[0] - z[2]) - p.psi_max, -1)
        return evs

    def initial_modes(self, y: np.ndarray, u: Inputs) -> Modes:
        p = self.p
        m = Modes(at_stop=1 if y[4] >= p.theta_max else (-1 if y[4] <= p.theta_min else 0))
        psi0 = y[0] - y[2]
        m.side = 1 if psi0 > p.psi_max else (-1 if psi0 < -p.psi_max else 0)
        if y[5] != 0:
            m.mode = int(np.sign(y[5]))
        else:
            self._start(y, u, m)
        return m

    def simulate(self, y0: np.ndarray, u: Inputs, t_eval: np.ndarray, modes: Modes | None = None) -> Trajectory:
        """Constant inputs u over t_eval. Pass the previous Trajectory's modes (and last state) to continue
        with new inputs: a held motor then re-checks breakaway, as at every change of the inputs."""
        p = self.p
        y = np.array(y0, dtype=float)
        if len(y) == 6:
            y = np.r_[y, y[4]]
        # the drive's states only for the electrical drive (so that the other drives' error norm, an
        # RMS over the states, is what it was before it existed)
        if p.drive != "electrical":
            y = y[:7]
        elif len(y) == 7:
            y = np.r_[y, 0.0, 0.0]
        if modes is None and p.drive == "electrical":  # the driver settled on the initial command
            y[7] = float(np.clip(u.tau_R / p.k, -p.current_max, p.current_max))
            y[8] = p.R * y[7] + p.k * p.N_R * y[5]
        if modes is None:
            m = self.initial_modes(y, u)
        else:
            m = Modes(**vars(modes))
            if m.mode == 0:
                self._start(y, u, m)
        t, t_end = float(t_eval[0]), float(t_eval[-1])
        ts, ys, events = [t_eval[:1]], [y[:, None]], []
        while t < t_end:
            evs = self._events(u, m)
            names = list(evs)
            mode, side, engaged = m.mode, m.side, self._engaged(m, m.mode)
            sol = solve_ivp(lambda _t, z: derivatives(z, u, mode, p, side, engaged), (t, t_end), y,
                            method=self.method, rtol=self.rtol, atol=self.atol, events=list(evs.values()),
                            t_eval=t_eval[t_eval > t])
            if not sol.success:
                raise RuntimeError(sol.message)
            fired = [i for i, te in enumerate(sol.t_events) if len(te)]
            if not fired:
                ts.append(sol.t)
                ys.append(sol.y)
                break
            i = min(fired, key=lambda k: sol.t_events[k][0])
            t_ev, y, name = float(sol.t_events[i][0]), sol.y_events[i][0].copy(), names[i]
            keep = np.asarray(sol.t) < t_ev
            ts.append(np.asarray(sol.t)[keep])
            ys.append(np.asarray(sol.y).reshape(len(y), -1)[:, keep])
            events.append((t_ev, name))
            if name == "rest":
                y[5] = 0.0
                m.mode = 0
                self._start(y, u, m)
            elif name == "stop":
                gap = y[6] - y[4] if p.backlash > 0 else 0.0
                y[4] = p.theta_max if m.mode > 0 else p.theta_min
                y[6] = y[4] + gap
                y[5] = 0.0
                m.at_stop, m.mode = m.mode, 0
                self._start(y, u, m)
            elif name == "engage":
                m.contact = m.mode
                y[6] = y[4] + m.mode * p.backlash / 2
                if m.at_stop == m.mode:  # the crank cannot give way: the motor stops dead
                    y[5] = 0.0
                    m.mode = 0
                    self._start(y, u, m)
                elif m.at_stop == -m.mode:
                    m.at_stop = 0
            elif name.startswith("breakaway"):
                direction = 1 if name == "breakaway +" else -1
                if self._engaged(m, direction):
                    m.at_stop = 0
                else:
                    m.contact = 0
                m.mode = direction
            elif name.startswith("contact"):
                m.side = 1 if name == "contact +" else -1
            else:
                m.side = 0
            t = t_ev
        if t >= t_end and t_eval[-1] > np.concatenate(ts)[-1]:  # an event exactly at the end
            ts.append(t_eval[-1:])
            ys.append(y[:, None])
        return Trajectory(np.concatenate(ts), np.concatenate(ys, axis=1), events, m)

    def simulate_segments(self, y0: np.ndarray, segments: list[tuple[Inputs, np.ndarray]]) -> Trajectory:
        """Piecewise-constant inputs: each (u, t_eval) segment starts where the previous one ended
        (t_eval[0] equal to the previous segment's last time; that sample is not repeated)."""
        y, modes, parts, events = np.array(y0, dtype=float), None, [], []
        for k, (u, t_eval) in enumerate(segments):
            tr = self.simulate(y, u, t_eval, modes)
            parts.append((tr.t, tr.y) if k == 0 else (tr.t[1:], tr.y[:, 1:]))
            events += tr.events
            y, modes = tr.y[:, -1], tr.modes
        return Trajectory(np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts], axis=1),
                          events, modes)


def initial_state(theta_R: float, psi: float = 0.0, w: float = 0.0) -> np.ndarray:
    """Joint at speed w with deflection psi, crank at theta_R at rest, motor centred in the play."""
    return np.array([psi, w, 0.0, w, theta_R, 0.0, theta_R, 0.0, 0.0])


def with_params(**changes: float) -> Params:
    return replace(P, **changes)
