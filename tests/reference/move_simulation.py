#!/usr/bin/env python3
"""Independent reference for flexloop's planned moves of the flexible-joint arm.

Run:  python3 tests/reference/move_simulation.py
Writes tests/reference/move_fixtures.json (deterministic, ~1 min) and prints
a table of the headline values. Needs numpy and scipy (`pip install scipy`);
python-control is not used. Written from the equations below, not from
flexloop's code.

Inputs, read from tests/reference/dual_workspace_result.json:
  controller.link, controller.motor  {num, den}, descending powers of s
                                     (C_link has a simple pole at s = 0);
  plant                              the nominal arm: Ja = 0.03, Jm = 0.004 kg m^2,
                                     g = 9.81 m/s^2, l = 0.135 m, M = 0.6 kg,
                                     k = 31 N m/rad, torque limit 2 N m;
  uncertainty_box                    k in [10, 55] N m/rad, M in [0.3, 1.2] kg.

Arm (eqs. 4-5 of the paper, nonlinear, no damping), state (qa, qa', qm, qm'):
    Ja qa'' + M g l sin qa + k (qa - qm) = 0
    Jm qm'' - k (qa - qm) = tau,         tau = clip(u, -2, 2).

Reference, rest to rest from q0 to q1 in T s:
    qa_ref(t) = q0 + (q1 - q0) p(t/T) for 0 <= t <= T, q1 after,
    p(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9
(p, p', ..., p'''' vanish at x = 0 and p - 1, p', ..., p'''' at x = 1; all
derivatives up to the 4th analytic, d^n/dt^n = T^-n d^n/dx^n).

Flat feedforward of the MODEL arm (k^ = 10, M^ = 0.3 for the runs: the box's
softest joint and lightest payload):
    qm_ref   = qa_ref + (Ja qa_ref'' + M^ g l sin qa_ref)/k^
    qm_ref'' = qa_ref'' + (Ja qa_ref'''' + M^ g l (cos qa_ref qa_ref'' - sin qa_ref qa_ref'^2))/k^
    u_ff     = Jm qm_ref'' - k^ (qa_ref - qm_ref)
(checked: qm_ref'' against a 5-point finite difference of qm_ref; with the
model arm itself the reference is an exact solution, so the runs at the
corner (10, 0.3) track qa_ref to integration accuracy -- asserted to 1e-8 rad).

Control law, e_link = qa_ref - qa, e_motor = qm_ref - qm:
    u = u_ff + C_link(s) e_link + C_motor(s) e_motor,
C_link = K/s + R(s), K = lim s C_link(s) = num(0)/(den(s)/s)(0), and
R = C_link - K/s = [(n2 - K) s + (n1 - K d1)]/(s^2 + d1 s + d2) (the exact
deflation: the constant term n0 - K d2 is 0 by the definition of K; R is
strictly proper, no pole at 0). Back-calculation anti-windup on the
integrator:
    x_I' = K e_link + (tau - u)/T_t,   T_t = R(0)/K  (T_t = inf: no anti-windup)
    u    = x_I + R(e_link) + C_motor(e_motor) + u_ff.
R and C_motor are realized in observable canonical form (output = first
state, so every controller state is of the size of a torque and the absolute
tolerance is meaningful). Both are strictly proper: u has no feedthrough
from the errors, it is a function of (t, state). 9 states in all:
(qa, qa', qm, qm', x_I, x_R1, x_R2, x_M1, x_M2), all zero at t = 0 (at rest
at q0 = 0; qm_ref(0) = 0 and u_ff(0) = 0).

Saturation is integrated as a hybrid system: modes "linear" (tau = u),
"+" (tau = 2), "-" (tau = -2), switched by terminal events of solve_ivp on
u - 2 and u + 2 with directions (linear -> + on u - 2 rising, linear -> - on
u + 2 falling, + -> linear on u - 2 falling, - -> linear on u + 2 rising), so
the right-hand side is smooth in every segment; the integration also breaks
at t = T (the reference's 5th derivative jumps there) and at the sample times
(the samples are step end points, not interpolated). Each segment's mode is
checked against u on its dense grid.

Duration: the shortest T with max_i |u_ff(T i/400)|, i = 0..400, computed with
k^ = 10 and the box's heaviest payload M = 1.2 kg, <= 0.8 * 2 N m
(`duration_torque_s`), and no shorter than three periods of the slowest joint
mode, 3 * 2 pi / sqrt(10 (Ja + Jm)/(Ja Jm)) = 0.3541 s (`joint_floor_s`). Bracket
[1e-3, 1] s (hi doubled until feasible), bisection until hi - lo <= 1e-3 hi,
T = hi; the runs use duration_s = max(T, joint_floor_s). Checked: the same bisection run to
1e-13 relative gives `duration_converged_s` with duration_converged_s <=
duration_s <= (1 + 1e-3) duration_converged_s, and no T on a 400-point
geometric scan of [1e-3 s, duration_converged_s) is feasible (the shortest).

Runs: 0 -> 0.5 rad (T is the joint floor), 0 -> 1 rad and 0 -> 1.5 rad, each
at its T, on the arms (k, M) in {(10, 0.3), (10, 1.2), (55, 0.3), (55, 1.2),
(31, 0.6)}, over [0, t_end], t_end = max(3 T, T + 15) s; the case `saturating`: 0 -> 1 rad, T = 0.2 s at
(10, 0.3), with the anti-windup (T_t = R(0)/K) and without it (T_t = inf).
Primary integration: DOP853, rtol 1e-12, atol 1e-12, max_step T/200 (a smaller
atol makes the model-arm runs, whose errors stay at 0, step on round-off).

Metrics per run (from the start of the move, t = 0):
  settling_time_2pct_s  first time after which |qa - q1| <= 0.02 |q1 - q0| to
                        t_end: the last grid exceedance (grid = every solver
                        step cut in 8) refined by brentq on the dense output
                        (xtol 1e-14); null if still outside at t_end;
  overshoot_pct         100 max(0, max qa - q1)/|q1 - q0|, the grid maximum
                        refined by bounded Brent (xatol 1e-13) on the dense
                        output; an excess max qa - q1 <= 1e-9 |q1 - q0| is
                        round-off (the model arms reach q1 at T from below
                        and stay there): overshoot 0;
  peak_qa_rad, peak_qa_time_s  (q1 and null when the overshoot is 0);
  peak_abs_tau_nm       max |tau| (refined the same way; exactly 2 when the
                        law saturates), peak_abs_tau_time_s (null when 2 is
                        held on an interval);
  peak_abs_u_nm         max |u| of the unclipped law (refined);
  saturation_time_s     total time with |u| > 2 (sum of the "+"/"-"
                        segments, their ends from the events; 0 if none),
                        saturation_intervals_s [[t_on, t_off], ...];
  max_abs_tracking_error_rad  max |qa_ref - qa| on the grid;
  final_qa_rad          qa(t_end);
  samples               t in {0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0} s:
                        qa_rad, qm_rad, tau_nm (and u_nm, qa_ref_rad).

Checks (the script stops on an assertion):
  * every run integrated a second way: LSODA (Adams/BDF, a different method
    family and error control), rtol 1e-12, atol 1e-14, with a different
    controller realization (scipy.signal.tf2ss controllable form, states
    rescaled by diag(|C_i|)); samples of qa, qm, tau agree to 1e-8,
    settling times to 1e-9 s, overshoot to 1e-8 %, peak |tau| and |u| to
    1e-9 N m, saturation time to 1e-10 s (the largest differences found
    are stored under `checks`). (Radau was tried and is too slow here in
    pure Python; LSODA at rtol 1e-10 differs by ~1e-8, DOP853 at rtol 1e-10
    by ~1e-11.);
  * both realizations against C_link and C_motor at test frequencies (1e-12);
  * runs on the model arm (10, 0.3): |qa - qa_ref| <= 1e-8 rad on the grid, and the settling
    time equals T p^-1(0.98) (the reference's own 2 % time) to 1e-7 s;
  * the saturating case: overshoot with anti-windup < overshoot without.

Schema of move_fixtures.json (units: s, rad, N m, kg, N m/rad; floats in full
precision, null = none/undefined):
{
 "generator": {script, numpy_version, scipy_version, python_version, conventions},
 "plant": {ja_kg_m2, jm_kg_m2, g_m_s2, l_m, mass_kg, k_nm_per_rad,
           torque_limit_nm, equations},
 "controller": {link: {num, den}, motor: {num, den},
                integrator_gain_K, R: {num, den}, R0, tt_s (= R0/K), law},
 "box": {k_nm_per_rad: [10, 55], mass_kg: [0.3, 1.2]},
 "reference": {polynomial, feedforward, p_inverse_0_98 (x with p(x) = 0.98)},
 "settings": {torque_fraction: 0.8, duration_mass_kg: 1.2, duration_k_nm_per_rad: 10,
              joint_floor_s, model_k_nm_per_rad: 10, model_mass_kg: 0.3,
              duration_grid_points: 401,
              duration_bracket_s: [1e-3, 1.0], duration_rel_tol: 1e-3,
              arms: [[k, M], ...], sample_times_s, settling_band: 0.02,
              t_end_rule, integrator: {method, rtol, atol, max_step_rule,
              controller_realization}, check_integrator: {the same keys}},
 "moves": [ {
    "name", "from_rad", "to_rad", "duration_s", "duration_torque_s", "duration_converged_s",
    "duration_bracket_final_s": [lo, hi],
    "peak_abs_u_ff_heavy_nm" (max |u_ff| on the 401 points at M = 1.2, T = duration_s),
    "peak_abs_u_ff_model_nm" (the same with M^ = 0.3, the runs' feedforward),
    "t_end_s",
    "runs": [ run, ... ]  (arms in the order of settings.arms) } ],
 "saturating": {"name", "from_rad", "to_rad", "duration_s": 0.2, "t_end_s",
    "k_nm_per_rad": 10, "mass_kg": 0.3,
    "anti_windup": run, "no_anti_windup": run},
 "checks": {"max_abs_diff_primary_vs_check": {samples_qa_qm_tau, settling_time_s,
              overshoot_pct, peak_abs_tau_nm, peak_abs_u_nm, saturation_time_s},
            "tolerances": {the same keys}, "nominal_tracking_tolerance_rad"}
}
run = {"k_nm_per_rad", "mass_kg", "anti_windup": bool, "tt_s" (null = inf),
       "settling_time_2pct_s", "overshoot_pct", "peak_qa_rad", "peak_qa_time_s",
       "peak_abs_tau_nm", "peak_abs_tau_time_s", "peak_abs_u_nm",
       "peak_abs_u_time_s", "saturation_time_s", "saturation_intervals_s",
       "max_abs_tracking_error_rad", "final_qa_rad",
       "samples": [{"t_s", "qa_rad", "qm_rad", "tau_nm", "u_nm", "qa_ref_rad"}, ...]}
       (the values are the primary integration's; the check integration only
       asserts. At the model arm (10, 0.3) max_abs_tracking_error_rad ~1e-13 is the
       integration error.)
"""

import bisect
import json
import math
import sys

import numpy as np
from scipy import optimize, signal
from scipy.integrate import solve_ivp

HERE = __file__.rsplit("/", 1)[0] if "/" in __file__ else "."
EPS = np.finfo(float).eps

with open(HERE + "/dual_workspace_result.json") as fh:
    _WS = json.load(fh)
_P = _WS["plant"]
JA, JM, G_ACC, L_ARM = _P["ja_kg_m2"], _P["jm_kg_m2"], _P["g_m_s2"], _P["l_m"]
K_NOM, M_NOM, TAU_MAX = _P["k_nm_per_rad"], _P["mass_kg"], _P["torque_limit_nm"]
assert (JA, JM, G_ACC, L_ARM, K_NOM, M_NOM, TAU_MAX) == (0.03, 0.004, 9.81, 0.135, 31.0, 0.6, 2.0)
assert _P["link_damping_nms_per_rad"] == 0.0 and _P["motor_damping_nms_per_rad"] == 0.0
_BOX = _WS["uncertainty_box"]
K_BOX = (_BOX["k_nm_per_rad"]["from"], _BOX["k_nm_per_rad"]["to"])
M_BOX = (_BOX["mass_kg"]["from"], _BOX["mass_kg"]["to"])
assert K_BOX == (10.0, 55.0) and M_BOX == (0.3, 1.2)
# The feedforward's model arm: the box's softest joint and lightest payload.
K_HAT, M_HAT = K_BOX[0], M_BOX[0]
# The shortest duration: three periods of the slowest joint mode (two inertias
# on the spring k_min, gravity left out).
T_JOINT = 3.0 * 2.0 * math.pi / math.sqrt(K_BOX[0] * (JA + JM) / (JA * JM))
C_LINK = {k: [float(v) for v in _WS["controller"]["link"][k]] for k in ("num", "den")}
C_MOTOR = {k: [float(v) for v in _WS["controller"]["motor"][k]] for k in ("num", "den")}

TORQUE_FRACTION = 0.8
N_DUR = 401
DUR_BRACKET = (1e-3, 1.0)
DUR_REL = 1e-3
ARMS = [(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (31.0, 0.6)]
MOVES = [("0_to_0.5_rad", 0.0, 0.5), ("0_to_1_rad", 0.0, 1.0), ("0_to_1.5_rad", 0.0, 1.5)]
SAMPLE_T = [0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
BAND = 0.02
SUBDIV = 8
PRIMARY = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
CHECK = {"method": "LSODA", "rtol": 1e-12, "atol": 1e-14}
MAX_STEP_FRAC = 1.0 / 200.0
NO_OVERSHOOT = 1e-9  # max qa - q1 below this fraction of |q1 - q0| is round-off: overshoot 0
TOL = {"samples_qa_qm_tau": 1e-8, "settling_time_s": 1e-9, "overshoot_pct": 1e-8, "peak_abs_tau_nm": 1e-9,
       "peak_abs_u_nm": 1e-9, "saturation_time_s": 1e-10}

# ---------------------------------------------------------------- reference

P_COEF = np.array([70.0, -315.0, 540.0, -420.0, 126.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # descending, x^9 .. x^0
P_DER = [P_COEF]
for _ in range(4):
    P_DER.append(np.polyder(P_DER[-1]))
P_LISTS = [[float(c) for c in p] for p in P_DER]


def _horner(cs, x):
    v = 0.0
    for c in cs:
        v = v * x + c
    return v


def reference(t, q0, q1, T):
    """(qa, qa', qa'', qa''', qa'''') of the rest-to-rest reference at t."""
    if t >= T:
        return (q1, 0.0, 0.0, 0.0, 0.0)
    if t <= 0.0:
        return (q0, 0.0, 0.0, 0.0, 0.0)
    x = t / T
    d = q1 - q0
    return (q0 + d * _horner(P_LISTS[0], x),) + tuple(d * _horner(P_LISTS[n], x) / T ** n for n in range(1, 5))


def feedforward(t, q0, q1, T, k_hat, m_hat):
    """(qa_ref, qm_ref, u_ff, qm_ref'') of the model arm (k_hat, m_hat)."""
    qa, qa1, qa2, _, qa4 = reference(t, q0, q1, T)
    mgl = m_hat * G_ACC * L_ARM
    s, c = math.sin(qa), math.cos(qa)
    qm = qa + (JA * qa2 + mgl * s) / k_hat
    qm2 = qa2 + (JA * qa4 + mgl * (c * qa2 - s * qa1 * qa1)) / k_hat
    u = JM * qm2 - k_hat * (qa - qm)
    return qa, qm, u, qm2


def feedforward_vec(t, q0, q1, T, k_hat, m_hat):
    """feedforward on an array of times: (qa_ref, qm_ref, u_ff)."""
    x = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    d = q1 - q0
    qa = q0 + d * np.polyval(P_DER[0], x)
    qa1, qa2, qa4 = (d * np.polyval(P_DER[n], x) / T ** n for n in (1, 2, 4))
    mgl = m_hat * G_ACC * L_ARM
    s, c = np.sin(qa), np.cos(qa)
    qm = qa + (JA * qa2 + mgl * s) / k_hat
    qm2 = qa2 + (JA * qa4 + mgl * (c * qa2 - s * qa1 * qa1)) / k_hat
    return qa, qm, JM * qm2 - k_hat * (qa - qm)


def peak_ff(T, q0, q1, m_hat, k_hat=K_HAT):
    return max(abs(feedforward(T * i / (N_DUR - 1), q0, q1, T, k_hat, m_hat)[2]) for i in range(N_DUR))


def shortest_duration(q0, q1):
    budget = TORQUE_FRACTION * TAU_MAX
    feas = lambda T: peak_ff(T, q0, q1, M_BOX[1]) <= budget
    lo, hi = DUR_BRACKET
    assert not feas(lo)
    while not feas(hi):
        hi *= 2.0
        assert hi < 1e4
    lo0, hi0 = lo, hi
    while hi - lo > DUR_REL * hi:
        mid = 0.5 * (lo + hi)
        if feas(mid):
            hi = mid
        else:
            lo = mid
    T = hi
    bracket = [lo, hi]
    # the converged value, and "shortest": nothing below it on a scan is feasible
    lo, hi = lo0, hi0
    while hi - lo > 1e-13 * hi:
        mid = 0.5 * (lo + hi)
        if feas(mid):
            hi = mid
        else:
            lo = mid
    Tc = hi
    assert Tc <= T <= (1.0 + DUR_REL) * Tc, (T, Tc)
    for Ts in np.geomspace(DUR_BRACKET[0], Tc, 401)[:-1]:
        assert not feas(float(Ts)), Ts
    return T, Tc, bracket


# ---------------------------------------------------------------- controller

def split_link(num, den):
    """C_link = K/s + R(s): K, R = (rnum, rden), R(0)."""
    assert len(den) == 4 and den[0] == 1.0 and den[3] == 0.0 and len(num) == 3
    d1, d2 = den[1], den[2]
    n2, n1, n0 = num
    K = n0 / d2
    rnum = [n2 - K, n1 - K * d1]
    rden = [1.0, d1, d2]
    return K, rnum, rden, rnum[1] / d2


def obs_canonical(num, den):
    """Observable canonical form of a strictly proper num/den (den monic, order n)."""
    n = len(den) - 1
    num = [0.0] * (n - len(num)) + list(num)
    A = np.zeros((n, n))
    A[:, 0] = -np.array(den[1:])
    A[: n - 1, 1:] = np.eye(n - 1)
    B = np.array(num, dtype=float).reshape(n, 1)
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return A, B, C


def ctrb_scaled(num, den):
    """scipy tf2ss (controllable form), states rescaled so every entry of C is 1 in magnitude."""
    A, B, C, D = signal.tf2ss(num, den)
    assert np.all(D == 0)
    sc = np.where(np.abs(C[0]) > 0, np.abs(C[0]), 1.0)
    S, Si = np.diag(sc), np.diag(1.0 / sc)
    return S @ A @ Si, S @ B, C @ Si


def tf_at(num, den, s):
    return np.polyval(num, s) / np.polyval(den, s)


def ss_at(A, B, C, s):
    return complex((C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B))[0, 0])


K_INT, R_NUM, R_DEN, R0 = split_link(C_LINK["num"], C_LINK["den"])
TT = R0 / K_INT
assert TT > 0


def realization(kind):
    f = obs_canonical if kind == "observable" else ctrb_scaled
    AR, BR, CR = f(R_NUM, R_DEN)
    AM, BM, CM = f(C_MOTOR["num"], C_MOTOR["den"])
    for w in (0.05, 1.0, 13.0, 300.0, 742.0, 5e3, 1e5):
        s = 1j * w
        cl = K_INT / s + ss_at(AR, BR, CR, s)
        assert abs(cl - tf_at(C_LINK["num"], C_LINK["den"], s)) <= 1e-12 * abs(cl), (kind, w)
        cm = ss_at(AM, BM, CM, s)
        assert abs(cm - tf_at(C_MOTOR["num"], C_MOTOR["den"], s)) <= 1e-12 * abs(cm), (kind, w)
    return AR, BR, CR, AM, BM, CM


# ---------------------------------------------------------------- simulation

class Run:
    """One move on one arm: the hybrid integration and its dense output."""

    def __init__(self, q0, q1, T, k, M, t_end, tt, real, integ):
        self.q0, self.q1, self.T, self.k, self.M, self.t_end, self.tt = q0, q1, T, k, M, t_end, tt
        self.real = real
        AR, BR, CR, AM, BM, CM = real
        self.aR = [float(v) for v in AR.ravel()]
        self.bR = [float(v) for v in BR.ravel()]
        self.cR = [float(v) for v in CR.ravel()]
        self.aM = [float(v) for v in AM.ravel()]
        self.bM = [float(v) for v in BM.ravel()]
        self.cM = [float(v) for v in CM.ravel()]
        self.mgl = M * G_ACC * L_ARM
        self.inv_tt = 0.0 if math.isinf(tt) else 1.0 / tt
        self.segs = []  # (t0, t1, mode, OdeSolution)
        self._integrate(integ)

    def law(self, t, x):
        qa_r, qm_r, uff, _ = feedforward(t, self.q0, self.q1, self.T, K_HAT, M_HAT)
        cR, cM = self.cR, self.cM
        u = x[4] + cR[0] * x[5] + cR[1] * x[6] + cM[0] * x[7] + cM[1] * x[8] + uff
        return u, qa_r, qm_r

    def rhs(self, t, x, mode):
        qa, wa, qm, wm, _, r1, r2, m1, m2 = x
        u, qa_r, qm_r = self.law(t, x)
        tau = u if mode == 0 else mode * TAU_MAX
        el, em = qa_r - qa, qm_r - qm
        tw = self.k * (qa - qm)
        aR, bR, aM, bM = self.aR, self.bR, self.aM, self.bM
        return [
            wa,
            -(self.mgl * math.sin(qa) + tw) / JA,
            wm,
            (tau + tw) / JM,
            K_INT * el + (tau - u) * self.inv_tt,
            aR[0] * r1 + aR[1] * r2 + bR[0] * el,
            aR[2] * r1 + aR[3] * r2 + bR[1] * el,
            aM[0] * m1 + aM[1] * m2 + bM[0] * em,
            aM[2] * m1 + aM[3] * m2 + bM[1] * em,
        ]

    def _integrate(self, integ):
        stops = sorted({t for t in SAMPLE_T + [self.T] if 0.0 < t < self.t_end} | {self.t_end})
        x, t, mode = np.zeros(9), 0.0, 0
        max_step = self.T * MAX_STEP_FRAC
        ev_hi = lambda tt_, xx: self.law(tt_, xx)[0] - TAU_MAX
        ev_lo = lambda tt_, xx: self.law(tt_, xx)[0] + TAU_MAX
        ev_hi.terminal = ev_lo.terminal = True
        for t_stop in stops:
            while t < t_stop:
                if mode == 0:
                    ev_hi.direction, ev_lo.direction = 1.0, -1.0
                    events = [ev_hi, ev_lo]
                elif mode == 1:
                    ev_hi.direction = -1.0
                    events = [ev_hi]
                else:
                    ev_lo.direction = 1.0
                    events = [ev_lo]
                sol = solve_ivp(lambda tt_, xx: self.rhs(tt_, xx, mode), (t, t_stop), x, method=integ["method"],
                                rtol=integ["rtol"], atol=integ["atol"], max_step=max_step, dense_output=True, events=events)
                assert sol.status in (0, 1), sol.message
                t1 = float(sol.t[-1]) if sol.status == 1 else t_stop
                self.segs.append((t, t1, mode, sol.sol))
                x = sol.y[:, -1].copy()
                if sol.status == 1:
                    fired = [i for i, te in enumerate(sol.t_events) if len(te)]
                    assert len(fired) == 1
                    mode = (1 if events[fired[0]] is ev_hi else -1) if mode == 0 else 0
                t = t1
        self.starts = [s[0] for s in self.segs]

    def signals(self, t):
        """(qa, qm, tau, u, qa_ref) at one time from the dense output."""
        i = max(0, bisect.bisect_right(self.starts, t) - 1)
        t0, t1, mode, sol = self.segs[i]
        x = sol(min(max(t, t0), t1))
        u, qa_r, _ = self.law(t, x)
        tau = u if mode == 0 else mode * TAU_MAX
        return float(x[0]), float(x[2]), float(tau), float(u), float(qa_r)

    def grid_signals(self):
        """Every solver step cut in SUBDIV: times, qa, tau, u, qa_ref, and per-point mode."""
        out = []
        cR, cM = np.array(self.cR), np.array(self.cM)
        for j, (t0, t1, mode, sol) in enumerate(self.segs):
            pts = np.asarray(sol.ts)
            tg = np.concatenate([np.linspace(a, b, SUBDIV + 1)[:-1] for a, b in zip(pts[:-1], pts[1:])] + [[t1]])
            X = sol(tg)
            qa_r, _, uff = feedforward_vec(tg, self.q0, self.q1, self.T, K_HAT, M_HAT)
            u = X[4] + cR @ X[5:7] + cM @ X[7:9] + uff
            tau = u if mode == 0 else np.full_like(u, mode * TAU_MAX)
            out.append((tg, X[0], tau, u, qa_r, np.full(len(tg), mode)))
        return [np.concatenate([o[i] for o in out]) for i in range(6)]

    def metrics(self):
        tg, qa, tau, u, qar, modes = self.grid_signals()
        # each segment's mode agrees with u (to the event location accuracy)
        lin = modes == 0
        assert np.all(np.abs(u[lin]) <= TAU_MAX + 1e-9)
        assert np.all(modes[~lin] * u[~lin] >= TAU_MAX - 1e-9)
        d = abs(self.q1 - self.q0)
        band = BAND * d
        exc = np.abs(qa - self.q1) - band
        idx = np.nonzero(exc > 0)[0]
        ts = None
        if len(idx) and idx[-1] < len(tg) - 1:
            i = int(idx[-1])
            sgn = 1.0 if qa[i] > self.q1 else -1.0
            h = lambda t: sgn * (self.signals(t)[0] - self.q1) - band
            ts = float(optimize.brentq(h, tg[i], tg[i + 1], xtol=1e-14, rtol=4 * EPS))
        elif not len(idx):
            ts = 0.0

        def refine_max(f, vals):
            i = int(np.argmax(vals))
            tb, vb = float(tg[i]), float(vals[i])
            if 0 < i < len(tg) - 1:
                a, b = tg[i - 1], tg[i + 1]
                if b > a:
                    r = optimize.minimize_scalar(lambda t: -f(t), bounds=(a, b), method="bounded",
                                                 options={"xatol": 1e-13, "maxiter": 500})
                    if -r.fun > vb:
                        tb, vb = float(r.x), float(-r.fun)
            return tb, vb

        tpk, qpk = refine_max(lambda t: self.signals(t)[0], qa)
        if qpk - self.q1 <= NO_OVERSHOOT * d:  # no overshoot beyond the integration accuracy
            tpk, qpk = None, self.q1
        merged = []  # saturated intervals; adjacent segments of one sign (split at stop times) joined
        for t0, t1, mode, _ in self.segs:
            if mode == 0 or t1 <= t0:
                continue
            if merged and merged[-1][2] == mode and merged[-1][1] == t0:
                merged[-1][1] = t1
            else:
                merged.append([t0, t1, mode])
        sat_time = float(sum(t1 - t0 for t0, t1, _ in merged))
        if merged:
            ttau, tpeak = None, TAU_MAX
        else:
            ttau, tpeak = refine_max(lambda t: abs(self.signals(t)[2]), np.abs(tau))
        tu, upk = refine_max(lambda t: abs(self.signals(t)[3]), np.abs(u))
        samples = []
        for t in SAMPLE_T:
            if t <= self.t_end:
                a, m_, ta, uu, ar = self.signals(t)
                samples.append({"t_s": t, "qa_rad": a, "qm_rad": m_, "tau_nm": ta, "u_nm": uu, "qa_ref_rad": ar})
        return {
            "k_nm_per_rad": self.k,
            "mass_kg": self.M,
            "anti_windup": not math.isinf(self.tt),
            "tt_s": None if math.isinf(self.tt) else self.tt,
            "settling_time_2pct_s": ts,
            "overshoot_pct": 100.0 * max(0.0, qpk - self.q1) / d,
            "peak_qa_rad": qpk,
            "peak_qa_time_s": tpk,
            "peak_abs_tau_nm": tpeak,
            "peak_abs_tau_time_s": ttau,
            "peak_abs_u_nm": upk,
            "peak_abs_u_time_s": tu,
            "saturation_time_s": sat_time,
            "saturation_intervals_s": [[a, b] for a, b, _ in merged],
            "max_abs_tracking_error_rad": float(np.max(np.abs(qar - qa))),
            "final_qa_rad": float(qa[-1]),
            "samples": samples,
        }


REAL_P = realization("observable")
REAL_C = realization("controllable_scaled")
DIFFS = {"samples_qa_qm_tau": 0.0, "settling_time_s": 0.0, "overshoot_pct": 0.0, "peak_abs_tau_nm": 0.0,
         "peak_abs_u_nm": 0.0, "saturation_time_s": 0.0}


def simulate(q0, q1, T, k, M, t_end, tt):
    a = Run(q0, q1, T, k, M, t_end, tt, REAL_P, PRIMARY).metrics()
    b = Run(q0, q1, T, k, M, t_end, tt, REAL_C, CHECK).metrics()
    ds = max(abs(sa[f] - sb[f]) for sa, sb in zip(a["samples"], b["samples"]) for f in ("qa_rad", "qm_rad", "tau_nm"))
    assert ds <= TOL["samples_qa_qm_tau"], (k, M, ds)
    checks = [("settling_time_s", "settling_time_2pct_s", TOL["settling_time_s"]),
              ("overshoot_pct", "overshoot_pct", TOL["overshoot_pct"]),
              ("peak_abs_tau_nm", "peak_abs_tau_nm", TOL["peak_abs_tau_nm"]),
              ("peak_abs_u_nm", "peak_abs_u_nm", TOL["peak_abs_u_nm"]),
              ("saturation_time_s", "saturation_time_s", TOL["saturation_time_s"])]
    DIFFS["samples_qa_qm_tau"] = max(DIFFS["samples_qa_qm_tau"], ds)
    for key, f, tol in checks:
        assert (a[f] is None) == (b[f] is None), (f, a[f], b[f])
        if a[f] is not None:
            dd = abs(a[f] - b[f])
            assert dd <= tol, (k, M, f, a[f], b[f])
            DIFFS[key] = max(DIFFS[key], dd)
    assert len(a["saturation_intervals_s"]) == len(b["saturation_intervals_s"])
    return a


# ---------------------------------------------------------------- main

def fmt(x, spec):
    return "null" if x is None else format(x, spec)


def row(name, r):
    return (f"{name:>14} {r['k_nm_per_rad']:4.0f} {r['mass_kg']:4.1f} {'y' if r['anti_windup'] else 'n':>2} | "
            f"{fmt(r['settling_time_2pct_s'], '9.5f')} {r['overshoot_pct']:9.4f} {r['peak_abs_tau_nm']:7.4f} "
            f"{r['peak_abs_u_nm']:8.4f} {r['saturation_time_s']:8.5f} {r['max_abs_tracking_error_rad']:9.2e}")


def main():
    import scipy

    # qm_ref'' against a 5-point finite difference of qm_ref
    for (q0, q1, T) in ((0.0, 1.0, 0.37), (0.0, 1.5, 0.5)):
        for t in (0.05, 0.13, 0.21, 0.33):
            t = t * T / 0.37
            h = 1e-4 * T
            f = lambda tt: feedforward(tt, q0, q1, T, K_HAT, M_HAT)[1]
            fd = (-f(t + 2 * h) + 16 * f(t + h) - 30 * f(t) + 16 * f(t - h) - f(t - 2 * h)) / (12 * h * h)
            ex = feedforward(t, q0, q1, T, K_HAT, M_HAT)[3]
            assert abs(fd - ex) <= 1e-5 * max(1.0, abs(ex)), (t, fd, ex)
    # p: rest to rest
    for n in range(5):
        assert np.polyval(P_DER[n], 0.0) == 0.0
        assert abs(np.polyval(P_DER[n], 1.0) - (1.0 if n == 0 else 0.0)) < 1e-9
    x98 = optimize.brentq(lambda x: np.polyval(P_COEF, x) - (1.0 - BAND), 0.0, 1.0, xtol=1e-15, rtol=4 * EPS)

    out = {
        "generator": {
            "script": "tests/reference/move_simulation.py",
            "numpy_version": np.__version__,
            "scipy_version": scipy.__version__,
            "python_version": sys.version.split()[0],
            "conventions": "t = 0 at the start of the move; tau = clip(u, -2, 2); settling: first time after which |qa - q1| <= 2 % |q1 - q0| up to t_end; overshoot in % of |q1 - q0|; saturation_time = total time |u| > 2; feedforward of the model arm k^ = 10, M^ = 0.3 (the box's softest and lightest); duration from the model with M = 1.2, at least three periods of the slowest joint mode",
        },
        "plant": {
            "ja_kg_m2": JA, "jm_kg_m2": JM, "g_m_s2": G_ACC, "l_m": L_ARM, "mass_kg": M_NOM,
            "k_nm_per_rad": K_NOM, "torque_limit_nm": TAU_MAX,
            "equations": "Ja qa'' + M g l sin qa + k (qa - qm) = 0; Jm qm'' - k (qa - qm) = tau; tau = clip(u, -2, 2)",
        },
        "controller": {
            "link": C_LINK, "motor": C_MOTOR, "integrator_gain_K": K_INT,
            "R": {"num": R_NUM, "den": R_DEN}, "R0": R0, "tt_s": TT,
            "law": "u = u_ff + x_I + R(e_link) + C_motor(e_motor); x_I' = K e_link + (tau - u)/T_t; C_link = K/s + R; T_t = R(0)/K",
        },
        "box": {"k_nm_per_rad": list(K_BOX), "mass_kg": list(M_BOX)},
        "reference": {
            "polynomial": "qa_ref = q0 + (q1 - q0) p(t/T), p(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9; q1 for t > T",
            "feedforward": "qm_ref = qa_ref + (Ja qa_ref'' + M^ g l sin qa_ref)/k^; qm_ref'' = qa_ref'' + (Ja qa_ref'''' + M^ g l (cos qa_ref qa_ref'' - sin qa_ref qa_ref'^2))/k^; u_ff = Jm qm_ref'' - k^ (qa_ref - qm_ref)",
            "p_inverse_0_98": x98,
        },
        "settings": {
            "torque_fraction": TORQUE_FRACTION, "duration_mass_kg": M_BOX[1], "duration_k_nm_per_rad": K_HAT,
            "duration_grid_points": N_DUR, "duration_bracket_s": list(DUR_BRACKET), "duration_rel_tol": DUR_REL,
            "arms": [list(a) for a in ARMS], "sample_times_s": SAMPLE_T, "settling_band": BAND,
            "t_end_rule": "max(3 T, T + 15) s",
            "joint_floor_s": T_JOINT, "model_k_nm_per_rad": K_HAT, "model_mass_kg": M_HAT,
            "integrator": dict(PRIMARY, max_step_rule="T/200", controller_realization="observable canonical"),
            "check_integrator": dict(CHECK, max_step_rule="T/200", controller_realization="scipy tf2ss, states scaled by |C_i|"),
        },
        "moves": [],
    }
    hdr = f"{'move':>14} {'k':>4} {'M':>4} {'aw':>2} | {'Ts2% s':>9} {'OS %':>9} {'|tau|pk':>7} {'|u|pk':>8} {'sat s':>8} {'max|e|':>9}"
    for name, q0, q1 in MOVES:
        T_torque, Tc, br = shortest_duration(q0, q1)
        T = max(T_torque, T_JOINT)
        t_end = max(3.0 * T, T + 15.0)
        mv = {
            "name": name, "from_rad": q0, "to_rad": q1, "duration_s": T, "duration_torque_s": T_torque,
            "duration_converged_s": Tc,
            "duration_bracket_final_s": br,
            "peak_abs_u_ff_heavy_nm": peak_ff(T, q0, q1, M_BOX[1]),
            "peak_abs_u_ff_model_nm": peak_ff(T, q0, q1, M_HAT),
            "t_end_s": t_end, "runs": [],
        }
        print(f"{name}: T = {T!r} s (converged {Tc!r}), max|u_ff| at M = 1.2: {mv['peak_abs_u_ff_heavy_nm']:.6f} N m, t_end = {t_end:.4f} s")
        for k, M in ARMS:
            r = simulate(q0, q1, T, k, M, t_end, TT)
            if (k, M) == (K_HAT, M_HAT):
                assert r["max_abs_tracking_error_rad"] <= 1e-8, r["max_abs_tracking_error_rad"]
                assert r["saturation_time_s"] == 0.0
                assert abs(r["settling_time_2pct_s"] - x98 * T) <= 1e-7, (r["settling_time_2pct_s"], x98 * T)
            mv["runs"].append(r)
        out["moves"].append(mv)
    q0, q1, T = 0.0, 1.0, 0.2
    t_end = max(3.0 * T, T + 15.0)
    k, M = 10.0, 0.3
    aw = simulate(q0, q1, T, k, M, t_end, TT)
    naw = simulate(q0, q1, T, k, M, t_end, math.inf)
    assert aw["saturation_time_s"] > 0 and naw["saturation_time_s"] > 0
    assert aw["overshoot_pct"] < naw["overshoot_pct"], (aw["overshoot_pct"], naw["overshoot_pct"])
    out["saturating"] = {"name": "0_to_1_rad_T_0.2_s", "from_rad": q0, "to_rad": q1, "duration_s": T, "t_end_s": t_end,
                         "k_nm_per_rad": k, "mass_kg": M, "anti_windup": aw, "no_anti_windup": naw}
    out["checks"] = {"max_abs_diff_primary_vs_check": dict(DIFFS),
                     "tolerances": dict(TOL),
                     "nominal_tracking_tolerance_rad": 1e-8}

    print(hdr)
    print("-" * len(hdr))
    for mv in out["moves"]:
        for r in mv["runs"]:
            print(row(mv["name"], r))
    print(row("sat T=0.2", aw))
    print(row("sat T=0.2", naw))
    print("primary vs check, max abs differences:", {k_: f"{v:.2e}" for k_, v in DIFFS.items()})
    path = HERE + "/move_fixtures.json"
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
