"""Conventional direct torque control of two motors fed by one inverter, with variable
master-slave control (VMSC): a compiled switching law with explicit state.

One call per switching period Ts (the contract of :mod:`ev_common.switching`):

1. **Estimator** (voltage model, stationary alpha-beta frame, per motor k):

       psi_k[n] = psi_k[n-1] + Ts (v[n-1] - R_s (i_k[n-1] + i_k[n]) / 2) - Ts w_c psi_k[n-1]

   v[n-1] is the vector applied over the last period, from its switching state and the DC-bus
   voltage averaged over that period (``meas[MS_VDC_MEAN]``, see ev_common.switching); the
   currents come from the phase-current measurements (Clarke transform). Both motors share v.
   Device drops: with ``estimator_device_threshold_v`` / ``_slope_ohm`` (V0, r) the estimator
   takes each leg's drop off v[n-1], sign(i_k) (V0 + r |i_k|) with the leg's current (both
   motors') at the middle of the period, the usual on-state compensation of a drive's voltage
   model; 0 and 0 (the default): an ideal inverter, as the paper's. With a knee current
   ``estimator_device_knee_a`` (i_0 > 0) the threshold part ramps through zero,
   V0 clip(i / i_0, -1, 1) + r i: a leg whose current ripple crosses zero within the period
   conducts through the upper and the lower device in turn, and its mean drop goes through
   zero with the mean current, where the sign model flips by 2 V0 on the current's noise.
   Drift handling: with the period-mean bus voltage the integrand is the applied volt-seconds
   exactly, and the rig's current sensors have no offset, so the default is a pure integrator
   (measured: the estimate stays within 1e-4 Wb of the plant over the 20 s route). For studies
   with sensor offsets, ``w_c`` (``estimator_leak_rad_per_s``) turns it into 1/(s + w_c),
   bounding the drift at a magnitude error 1 - w_e / sqrt(w_e^2 + w_c^2) and a phase error
   atan(w_c / w_e), large at the low stator frequencies of a start (docs/controllers.md).
   **Blended estimator** (``estimator_crossover_rad_per_s`` w_x > 0; the closed-loop flux
   observer of Jansen and Lorenz, IEEE Trans. IA 30(1), 1994, in the stator-flux form of
   Lascu, Boldea and Blaabjerg, IEEE Trans. IA 36(1), 2000): a current model of the rotor
   flux with the measured speed w_r = p w_m and the controller's circuit (tau_r = L_r / R_r),

       d psi_r / dt = (L_m i_s - psi_r) / tau_r + J w_r psi_r,
       psi_s^i = (L_m / L_r) psi_r + sigma L_s i_s,

   integrated exactly over the period for the period's mean current, and the voltage model's
   integrand corrected toward it by a PI, u = 2 w_x (psi_s^i - psi_s) + w_x^2 int(psi_s^i -
   psi_s) dt (both on the previous sample). The estimate is then s^2 / (s + w_x)^2 of the
   voltage model plus (2 w_x s + w_x^2) / (s + w_x)^2 of the current model: the voltage model
   at stator frequencies well above w_x (where the resistance and drop errors are small
   against the back-EMF), the current model near standstill (where the pure integrator drifts
   on those errors), with no free integrator left at zero frequency.
   Torque: T_k = 3/2 p (psi_alpha i_beta - psi_beta i_alpha).
   **Sample delay** (``sample_delay_periods``): 0, the paper's ideal, acts on the samples of
   the period the vector is applied in; 1 acts on those of the period before, as a DSP does
   that samples at a period's start and updates its switches at the next (:func:`delay_samples`):
   the estimator then integrates the vector applied between those samples and the ones before.
2. **Master strategy** (``master_strategy``, parameter ``P_MASTER_MODE``):

   - ``vmsc`` (-1, paper 2.3): the master is the motor with the lowest torque; its stator flux
     is regulated, the slave's flux evolves freely. "Lowest" is |T| (the lighter-loaded motor,
     in motoring and braking alike). Anti-chatter guard: the master changes only when the
     slave's |T| is lower than the master's by more than ``master_guard_n_m`` *and* the master
     has held for ``master_dwell_s``;
   - ``max_flux`` (-2): the master is the motor with the larger estimated flux, so that the
     regulated flux bounds both from above and neither motor over-fluxes, whichever way the
     torque goes (the paper's rule regulates the lighter-loaded motor, and when regenerating
     that can leave the slave's flux rising). Anti-chatter guard: the master changes only
     when the slave's |psi| exceeds the master's by more than the flux half band b_phi *and*
     the master has held for ``master_dwell_s``;
   - ``fixed_front`` (0), ``fixed_rear`` (1): that motor is always the master;
   - ``mean`` (2): no master (``master`` = 0.5 in the state): the flux comparator and the
     sector see the mean of the two motors' estimated flux vectors, psi = (psi_1 + psi_2) / 2,
     and both torque comparators the mean torque error e_T = (e_T1 + e_T2) / 2 (the classic
     averaged parallel control of multi-machine drives).
3. **Comparators**: flux, two-level on e_phi = phi* - |psi_master| with half band b_phi
   (1: increase); torque, three-level per motor on e_T = T* - T with half band b_T: +1 when
   e_T >= b_T, -1 when e_T <= -b_T, back to 0 when e_T crosses zero, else held.
   A period in which the two motors' comparators ask for different actions (c_1 != c_2,
   one at 0 and the other at +/-1 included) is a *conflict*: the state counts them
   (``torque_conflicts``), so the share of periods in which the torque rule below decides
   something is exact, from any recording (ev_rig.compare).
4. **Torque rule** (how the two torque states make one): c = sign(c_1 + c_2),

       c_1 \\ c_2 |  +1   0  -1
       ----------+--------------
          +1     |  +1  +1   0
           0     |  +1   0  -1
          -1     |   0  -1  -1

   the crisp form of the paper's Table 1, made symmetric: the paper lists (eTem1 = P,
   eTem2 = N) -> N but (eTem1 = N, eTem2 = P) -> Z; nothing distinguishes motor 1 from motor 2
   on one inverter, so both conflicts give 0 (zero vector) here.
5. **Switching table** (Takahashi and Noguchi 1986): sector s = 1..6 of the master's flux angle
   (sector 1: -30 .. 30 degrees); flux up and torque up -> V(s+1), flux up and torque down ->
   V(s-1), flux down -> V(s+2) / V(s-2), torque hold -> a zero vector (V7 or V0, whichever
   changes one leg from the adjacent active vectors).
6. **Current limit and derating** (``current_limit_a`` I_max > 0; 0, the paper's, limits
   nothing), for both motors of the inverter, master and slave alike, in every law of the
   family (step 1 and :func:`apply_vector`, which they all pass through):

   - *torque through the model*: each motor's torque reference is clipped to the torque the
     flux reference phi* gives in steady state (:func:`current_limited_torque`) at the
     current I_max less one period's current step of an active vector, (2/3) V_dc Ts /
     (sigma L_s) (the comparators' ripple rides on the mean current), times the derating
     factor of its measured winding temperature T_w, f = clip(1 - (T_w - T_start) / span, 0,
     1), or of the inverter's hottest junction T_j (``meas[MS_TJ]``) by its own start and
     span, whichever is lower. The reference, not the estimate: at a start from zero flux
     the estimate's limit is zero, the torque comparators would hold and the table's zero
     vectors never magnetise the machine; the transient currents of magnetising, and of a
     slave whose flux runs away, are the override's;
   - *vector override*: with each motor's back-EMF e_k = d(psi_k - sigma L_s i_k)/dt, taken
     from the last period, the current at the end of the coming period is predicted,
     i_k' = i_k + Ts / (sigma L_s) (v - R_s i_k - e_k) (two periods with a sample delay: the
     vector already committed, then the new one). When the table's vector would take either
     motor's |i_k'| past I_max, a vector whose prediction stays within I_max replaces it: one
     that moves the regulated flux toward its reference (or a zero vector), the nearest to
     the table's on the voltage hexagon, a zero vector first among equals (the least
     predicted peak when none stays within): the law's intent, bent as little as the limit
     needs, and never by draining the flux (:func:`current_limit_override`). Both are
     counted in the state (``torque_limited_periods``, ``current_overrides``).

   The speed loop does not see the law's limit: its integrator winds up to its own torque
   limit at most (clamping), as a drive's speed loop does above a torque controller's limit.
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit, jit_inline
from ev_common.switching import (
    MS_MOTOR,
    MS_TJ,
    MS_TW,
    MS_VDC,
    MS_VDC_MEAN,
    N_MEAS,
    VECTOR_SWITCHES,
    SwitchingLaw,
    blanking_error,
    clarke,
    table_crc32,
    vector_voltage,
)
from ev_common.topics import MEASUREMENT_CHANNELS
from ev_controllers.params import MASTER_STRATEGIES, DtcParams

# --- params layout ---------------------------------------------------------------------------
P_T_REF = 0            # 2: torque references of the front and rear motor of the side (N m)
P_PSI_REF = 2          # stator flux reference (Wb)
P_PSI_BAND = 3
P_T_BAND = 4
P_RS = 5
P_POLE_PAIRS = 6
P_TS = 7               # switching period (s)
P_LEAK = 8
P_GUARD = 9
P_DWELL = 10           # dwell in periods
P_MASTER_MODE = 11     # -1: VMSC; 0 or 1: that motor is always master; 2: mean
P_V_DROP = 12          # the estimator's model of a device's drop: threshold (V) ...
P_R_DROP = 13          # ... and slope (ohm); both 0: an ideal inverter (the paper's)
P_KNEE = 14            # ... and the knee current below which the threshold ramps (A; 0: sign)
P_CROSSOVER = 15       # the blended estimator's crossover (rad/s; 0: the voltage model alone)
P_RR = 16              # the current model's circuit: R_r (ohm), L_s, L_r, L_m (H)
P_LS = 17
P_LR = 18
P_LM = 19
P_DEAD = 20            # the estimator's model of the inverter's dead time (s; 0: none)
P_DELAY = 21           # sample delay (periods: 0, the paper's ideal; 1, a DSP's computation)
P_I_LIMIT = 22         # each motor's stator current limit (A, amplitude; 0: none)
P_DERATE_START = 23    # the winding temperature where the torque limit starts to fall (degC)
P_DERATE_SPAN = 24     # ... and the span over which it falls to none (K; 0: no derating)
P_J_START = 25         # the same for the inverter's hottest junction (degC) ...
P_J_SPAN = 26          # ... and its span (K; 0: no derating by the junctions)
N_PARAMS = 27
PARAM_NAMES = ('torque_reference_n_m_front', 'torque_reference_n_m_rear', 'flux_reference_wb',
               'flux_band_wb', 'torque_band_n_m', 'r_s_ohm', 'pole_pairs', 'ts_s',
               'estimator_leak_rad_per_s', 'master_guard_n_m', 'master_dwell_periods',
               'master_mode', 'estimator_device_threshold_v', 'estimator_device_slope_ohm',
               'estimator_device_knee_a', 'estimator_crossover_rad_per_s', 'r_r_ohm', 'l_s_h',
               'l_r_h', 'l_m_h', 'estimator_dead_time_s', 'sample_delay_periods',
               'current_limit_a', 'winding_derating_start_degc', 'winding_derating_span_k',
               'junction_derating_start_degc', 'junction_derating_span_k')

# --- state layout ----------------------------------------------------------------------------
S_PSI = 0              # 4: estimated psi_s alpha, beta of front, then rear (Wb)
S_I_PREV = 4           # 4: i_s alpha, beta of front, then rear at the previous call (A)
S_V_PREV = 8           # 2: v alpha, beta applied over the period that just ended (V)
S_C_PHI = 10           # flux comparator state (0, 1)
S_C_T = 11             # 2: torque comparator states (-1, 0, 1)
S_MASTER = 13          # 0: front, 1: rear
S_DWELL = 14           # periods since the last master change
S_T_EST = 15           # 2: estimated torques (N m)
S_PSI_MAG = 17         # 2: estimated flux magnitudes (Wb)
S_SECTOR = 19          # sector of the master's flux, 1..6
S_C_T_COMBINED = 20    # combined torque state (-1, 0, 1)
S_STARTED = 21         # 0 before the first call
S_VECTOR = 22          # vector chosen (0..7)
S_MASTER_CHANGES = 23  # number of master changes so far
S_CONFLICTS = 24       # periods so far whose two torque states differed
S_PSI_R = 25           # 4: the current model's rotor flux alpha, beta of front, then rear (Wb)
S_OBS_U = 29           # 4: the blend's integral term alpha, beta of front, then rear (V)
S_VECTOR_PREV = 33     # the vector chosen the call before the last (0..7)
S_MEAS_PREV = 34       # N_MEAS: the samples the next call acts on, with a sample delay
S_T_LIMIT = 34 + N_MEAS  # 2: each motor's torque limit this period (N m; 0 without a limit)
S_DERATE = S_T_LIMIT + 2  # 2: each motor's derating factor (1: none)
S_EMF = S_DERATE + 2   # 4: back-EMF e alpha, beta of front, then rear (V; with a limit)
S_LIMITED = S_EMF + 4  # periods so far in which a torque reference passed its limit
S_OVERRIDES = S_LIMITED + 1  # periods so far whose vector the current limit replaced
N_STATE = S_OVERRIDES + 1
STATE_NAMES = ('psi_alpha_wb_front', 'psi_beta_wb_front', 'psi_alpha_wb_rear',
               'psi_beta_wb_rear', 'i_alpha_a_front', 'i_beta_a_front', 'i_alpha_a_rear',
               'i_beta_a_rear', 'v_alpha_v', 'v_beta_v', 'flux_state', 'torque_state_front',
               'torque_state_rear', 'master', 'master_dwell_periods', 'torque_n_m_front',
               'torque_n_m_rear', 'psi_wb_front', 'psi_wb_rear', 'sector',
               'torque_state_combined', 'started', 'vector', 'master_changes',
               'torque_conflicts', 'psi_r_alpha_wb_front', 'psi_r_beta_wb_front',
               'psi_r_alpha_wb_rear', 'psi_r_beta_wb_rear', 'observer_u_alpha_v_front',
               'observer_u_beta_v_front', 'observer_u_alpha_v_rear', 'observer_u_beta_v_rear',
               'vector_before', *(f'delayed_{c}' for c in MEASUREMENT_CHANNELS),
               'torque_limit_n_m_front', 'torque_limit_n_m_rear', 'derating_front',
               'derating_rear', 'emf_alpha_v_front', 'emf_beta_v_front', 'emf_alpha_v_rear',
               'emf_beta_v_rear', 'torque_limited_periods', 'current_overrides')

#: SWITCHING_TABLE[flux state (0: decrease, 1: increase), torque state + 1, sector - 1]
SWITCHING_TABLE = np.zeros((2, 3, 6), dtype=np.int64)
for _s in range(6):
    SWITCHING_TABLE[1, 2, _s] = (_s + 1) % 6 + 1        # V(s+1)
    SWITCHING_TABLE[1, 0, _s] = (_s - 1) % 6 + 1        # V(s-1)
    SWITCHING_TABLE[0, 2, _s] = (_s + 2) % 6 + 1        # V(s+2)
    SWITCHING_TABLE[0, 0, _s] = (_s - 2) % 6 + 1        # V(s-2)
    # zero vector one leg away from the active vectors around it: V7 after V2/V6 in sector 1
    SWITCHING_TABLE[1, 1, _s] = 7 if _s % 2 == 0 else 0
    SWITCHING_TABLE[0, 1, _s] = 0 if _s % 2 == 0 else 7

_SECTOR_WIDTH = math.pi / 3.0
#: P_MASTER_MODE of each master strategy (module docstring, step 2).
MASTER_MODES = dict(zip(MASTER_STRATEGIES, (-1, 0, 1, 2, -2)))
MEAN_MODE = 2.0
MAX_FLUX_MODE = -2.0
#: The ``master`` state slot in mean mode: neither motor.
NO_MASTER = 0.5


@jit
def _torque_comparator(c, e, band):
    if e >= band:
        return 1.0
    if e <= -band:
        return -1.0
    if (c > 0.0 and e <= 0.0) or (c < 0.0 and e >= 0.0):
        return 0.0
    return c


@jit
def sector_of(psi_alpha, psi_beta):
    """Sector 1..6 of a flux angle; sector 1 spans -30 .. 30 degrees."""
    theta = math.atan2(psi_beta, psi_alpha)
    return int(math.floor(theta / _SECTOR_WIDTH + 0.5)) % 6 + 1


@jit
def pole_drop(i, v0, r, knee):
    """The drop a pole with current ``i`` (A) loses (V, the sign of i): sign(i) (v0 + r |i|),
    whichever device (IGBT or diode) carries it; with ``knee`` > 0 the threshold part ramps
    through zero, v0 clip(i / knee, -1, 1) + r i (step 1)."""
    if knee > 0.0:
        return v0 * min(max(i / knee, -1.0), 1.0) + r * i
    return math.copysign(v0 + r * abs(i), i) if i != 0.0 else 0.0


@jit
def device_drop_voltage(i_alpha, i_beta, v0, r, knee):
    """The alpha-beta voltage the devices of one inverter take off its vector with leg
    currents (i_alpha, i_beta) (A): each pole loses :func:`pole_drop`. Returns (d_alpha,
    d_beta) (V, to add)."""
    s3 = math.sqrt(3.0)
    i_a = i_alpha
    i_b = -0.5 * i_alpha + 0.5 * s3 * i_beta
    i_c = -0.5 * i_alpha - 0.5 * s3 * i_beta
    d_a = -pole_drop(i_a, v0, r, knee)
    d_b = -pole_drop(i_b, v0, r, knee)
    d_c = -pole_drop(i_c, v0, r, knee)
    return (2.0 * d_a - d_b - d_c) / 3.0, (d_b - d_c) / s3


@jit
def current_model_step(state, params, k, i_al, i_be, omega_m, ts):
    """The blended estimator's current model of motor ``k`` over one period (step 1): the
    rotor flux psi_r <- e^(a Ts) psi_r + (e^(a Ts) - 1) / a (L_m / tau_r) i, exact for the
    period's mean current i and speed, with a = -1 / tau_r + j p w_m."""
    lm = params[P_LM]
    inv_tau = params[P_RR] / params[P_LR]
    w = params[P_POLE_PAIRS] * omega_m
    decay = math.exp(-inv_tau * ts)
    c, s = decay * math.cos(w * ts), decay * math.sin(w * ts)
    # (e^(a Ts) - 1) / a with a = -inv_tau + j w: (c - 1 + j s) (-inv_tau - j w) / |a|^2
    den = inv_tau * inv_tau + w * w
    g_re = (-(c - 1.0) * inv_tau + s * w) / den
    g_im = (-s * inv_tau - (c - 1.0) * w) / den
    u_re, u_im = lm * inv_tau * i_al, lm * inv_tau * i_be
    pr = S_PSI_R + 2 * k
    p_re, p_im = state[pr], state[pr + 1]
    state[pr] = c * p_re - s * p_im + g_re * u_re - g_im * u_im
    state[pr + 1] = s * p_re + c * p_im + g_re * u_im + g_im * u_re


@jit
def current_model_stator_flux(state, params, k, i_al, i_be):
    """psi_s^i = (L_m / L_r) psi_r + sigma L_s i_s of motor ``k`` (Wb): the current model's
    stator flux at current (i_al, i_be)."""
    lm, lr, ls = params[P_LM], params[P_LR], params[P_LS]
    sigma_ls = ls - lm * lm / lr
    pr = S_PSI_R + 2 * k
    return lm / lr * state[pr] + sigma_ls * i_al, lm / lr * state[pr + 1] + sigma_ls * i_be


@jit_inline
def delay_samples(state, params, meas):
    """A one-period computation delay, as a DSP has it (``sample_delay_periods`` = 1): the
    samples taken at this period's start are stored, and ``meas`` is overwritten with those
    of the call before, which the law then acts on; its vector still applies from this
    period's start. The first call has no earlier samples and acts on its own. Returns True
    when the samples were exchanged (not on the first call, nor without a delay)."""
    if params[P_DELAY] == 0.0:
        return False
    started = state[S_STARTED] > 0.0
    for k in range(N_MEAS):
        now = meas[k]
        if started:
            meas[k] = state[S_MEAS_PREV + k]
        state[S_MEAS_PREV + k] = now
    return started


@jit
def dtc_estimate(state, params, meas):
    """Step 1 of the law: update the flux and torque estimates of both motors in ``state``.

    With a sample delay (``sample_delay_periods`` = 1, module docstring) it first exchanges
    ``meas`` for the samples of the call before (:func:`delay_samples`), so the law acts on
    those, and integrates the vector that was applied between them and the samples before."""
    delayed = delay_samples(state, params, meas)
    ts = params[P_TS]
    rs = params[P_RS]
    leak = params[P_LEAK]
    started = state[S_STARTED] > 0.0
    # the volt-seconds of the vector applied over the period that just ended, from the bus
    # voltage averaged over that period
    vector = int(state[S_VECTOR_PREV]) if delayed else int(state[S_VECTOR])
    v_a, v_b = vector_voltage(vector, meas[MS_VDC_MEAN])
    i_f_al, i_f_be = clarke(meas[MS_MOTOR], meas[MS_MOTOR + 1], meas[MS_MOTOR + 2])
    i_r_al, i_r_be = clarke(meas[MS_MOTOR + 4], meas[MS_MOTOR + 5], meas[MS_MOTOR + 6])
    if started and (params[P_V_DROP] != 0.0 or params[P_R_DROP] != 0.0):
        # less the devices' drops (module docstring, step 1), with each leg's current (both
        # motors') at the middle of the period
        leg_al = 0.5 * (state[S_I_PREV] + state[S_I_PREV + 2] + i_f_al + i_r_al)
        leg_be = 0.5 * (state[S_I_PREV + 1] + state[S_I_PREV + 3] + i_f_be + i_r_be)
        d_a, d_b = device_drop_voltage(leg_al, leg_be, params[P_V_DROP], params[P_R_DROP],
                                       params[P_KNEE])
        v_a += d_a
        v_b += d_b
    state[S_V_PREV] = v_a
    state[S_V_PREV + 1] = v_b
    cross = params[P_CROSSOVER]
    for k in range(2):
        if k == 0:
            i_al, i_be = i_f_al, i_f_be
        else:
            i_al, i_be = i_r_al, i_r_be
        pa = S_PSI + 2 * k
        if started:
            ia_prev, ib_prev = state[S_I_PREV + 2 * k], state[S_I_PREV + 2 * k + 1]
            psi_a, psi_b = state[pa], state[pa + 1]
            d_a = v_a - rs * 0.5 * (ia_prev + i_al) - leak * psi_a
            d_b = v_b - rs * 0.5 * (ib_prev + i_be) - leak * psi_b
            if cross > 0.0:
                # the blend: toward the current model's flux at the previous sample
                cm_a, cm_b = current_model_stator_flux(state, params, k, ia_prev, ib_prev)
                e_a, e_b = cm_a - psi_a, cm_b - psi_b
                pu = S_OBS_U + 2 * k
                d_a += 2.0 * cross * e_a + state[pu]
                d_b += 2.0 * cross * e_b + state[pu + 1]
                state[pu] += ts * cross * cross * e_a
                state[pu + 1] += ts * cross * cross * e_b
                current_model_step(state, params, k, 0.5 * (ia_prev + i_al),
                                   0.5 * (ib_prev + i_be), meas[MS_MOTOR + 4 * k + 3], ts)
            if params[P_I_LIMIT] > 0.0:
                # the back-EMF over the period, d(psi - sigma L_s i)/dt (step 6)
                sl = params[P_LS] - params[P_LM] * params[P_LM] / params[P_LR]
                state[S_EMF + 2 * k] = d_a - sl * (i_al - ia_prev) / ts
                state[S_EMF + 2 * k + 1] = d_b - sl * (i_be - ib_prev) / ts
            state[pa] = psi_a + ts * d_a
            state[pa + 1] = psi_b + ts * d_b
        state[S_I_PREV + 2 * k] = i_al
        state[S_I_PREV + 2 * k + 1] = i_be
        psi_a, psi_b = state[pa], state[pa + 1]
        state[S_T_EST + k] = 1.5 * params[P_POLE_PAIRS] * (psi_a * i_be - psi_b * i_al)
        state[S_PSI_MAG + k] = math.sqrt(psi_a * psi_a + psi_b * psi_b)
    state[S_STARTED] = 1.0
    if params[P_I_LIMIT] > 0.0:
        dtc_limits(state, params, meas)


@jit
def current_limited_torque(psi_s_wb, i_max_a, pole_pairs, l_s_h, sigma):
    """The most torque (N m) a machine with stator flux |psi_s| gives in steady state with
    a stator current of amplitude at most ``i_max_a`` (step 6).

    In stator-flux coordinates (psi_s = psi real, i_s = i_d + j i_q) the cage's steady state
    is (psi - L_s i_d)(psi - sigma L_s i_d) = -sigma L_s^2 i_q^2 and T = 3/2 p psi i_q. With
    |i_s| = I_max the quadratic terms cancel: i_d = (psi^2 + sigma L_s^2 I_max^2) /
    ((1 + sigma) L_s psi), i_q = sqrt(I_max^2 - i_d^2). It is 0 when the flux alone takes
    more than I_max (psi / L_s >= I_max) and the breakdown torque 3/4 p (1 - sigma) psi^2 /
    (sigma L_s) when the limit lies beyond the breakdown point, i_d >= (1 + sigma) psi /
    (2 sigma L_s) (the torque maximum of constant stator flux)."""
    psi = psi_s_wb
    if psi <= 0.0 or psi / l_s_h >= i_max_a:
        return 0.0
    i_d = (psi * psi + sigma * l_s_h * l_s_h * i_max_a * i_max_a) / ((1.0 + sigma) * l_s_h * psi)
    if i_d >= (1.0 + sigma) * psi / (2.0 * sigma * l_s_h):
        return 0.75 * pole_pairs * (1.0 - sigma) * psi * psi / (sigma * l_s_h)
    return 1.5 * pole_pairs * psi * math.sqrt(i_max_a * i_max_a - i_d * i_d)


@jit_inline
def derating(t_w_degc, start_degc, span_k):
    """The torque limit's factor at winding temperature T_w: clip(1 - (T_w - start) / span,
    0, 1); 1 without derating (span 0)."""
    if span_k <= 0.0:
        return 1.0
    return min(max(1.0 - (t_w_degc - start_degc) / span_k, 0.0), 1.0)


@jit
def dtc_limits(state, params, meas):
    """Step 6's torque limit of both motors for this period, at the flux reference and their
    measured winding temperatures, and the count of periods whose reference passes it; with
    a limit only (``current_limit_a`` > 0: the caller, :func:`dtc_estimate`, checks)."""
    i_max = params[P_I_LIMIT]
    ls = params[P_LS]
    sigma = 1.0 - params[P_LM] * params[P_LM] / (ls * params[P_LR])
    limited = False
    # headroom for the comparators' ripple: one period of an active vector moves a current by
    # up to (2/3) V_dc Ts / (sigma L_s) (~11 A here), which the steady limit leaves free
    step = 2.0 / 3.0 * meas[MS_VDC] * params[P_TS] / (sigma * ls)
    t_i = current_limited_torque(params[P_PSI_REF], max(i_max - step, 0.0),
                                 params[P_POLE_PAIRS], ls, sigma)
    f_j = derating(meas[MS_TJ], params[P_J_START], params[P_J_SPAN])
    for k in range(2):
        f = min(derating(meas[MS_TW + k], params[P_DERATE_START], params[P_DERATE_SPAN]), f_j)
        t_lim = f * t_i
        state[S_DERATE + k] = f
        state[S_T_LIMIT + k] = t_lim
        if abs(params[P_T_REF + k]) > t_lim:
            limited = True
    if limited:
        state[S_LIMITED] += 1.0


@jit
def vmsc_master(state, params):
    """Step 2: the master motor (0 front, 1 rear) after this period's guard rule."""
    mode = params[P_MASTER_MODE]
    if mode == MEAN_MODE:
        state[S_MASTER] = NO_MASTER
        return 0
    if mode >= 0.0:
        state[S_MASTER] = mode
        return int(mode)
    m = int(state[S_MASTER])
    other = 1 - m
    if mode == MAX_FLUX_MODE:
        change = state[S_PSI_MAG + other] > state[S_PSI_MAG + m] + params[P_PSI_BAND]
    else:
        change = abs(state[S_T_EST + other]) < abs(state[S_T_EST + m]) - params[P_GUARD]
    if state[S_DWELL] >= params[P_DWELL] and change:
        m = other
        state[S_MASTER] = m
        state[S_DWELL] = 0.0
        state[S_MASTER_CHANGES] += 1.0
    else:
        state[S_DWELL] += 1.0
    return m


@jit
def controlled_flux(state, params, master):
    """(alpha, beta, magnitude) in Wb of the stator flux the vector regulates: the master's
    estimate, or in mean mode the mean of both motors' estimates (step 2)."""
    if params[P_MASTER_MODE] == MEAN_MODE:
        a = 0.5 * (state[S_PSI] + state[S_PSI + 2])
        b = 0.5 * (state[S_PSI + 1] + state[S_PSI + 3])
    else:
        a = state[S_PSI + 2 * master]
        b = state[S_PSI + 2 * master + 1]
    return a, b, math.sqrt(a * a + b * b)


@jit
def torque_errors(state, params):
    """(e_T1, e_T2) = T*_k - T_k in N m of the front and rear motor, T*_k within its current
    limit (step 6); in mean mode both are the mean error (step 2)."""
    t1, t2 = params[P_T_REF], params[P_T_REF + 1]
    if params[P_I_LIMIT] > 0.0:
        t1 = min(max(t1, -state[S_T_LIMIT]), state[S_T_LIMIT])
        t2 = min(max(t2, -state[S_T_LIMIT + 1]), state[S_T_LIMIT + 1])
    e1 = t1 - state[S_T_EST]
    e2 = t2 - state[S_T_EST + 1]
    if params[P_MASTER_MODE] == MEAN_MODE:
        e = 0.5 * (e1 + e2)
        return e, e
    return e1, e2


@jit
def count_conflict(state):
    """Step 3's conflict count: one more if this period's two torque states differ."""
    if state[S_C_T] != state[S_C_T + 1]:
        state[S_CONFLICTS] += 1.0


@jit
def torque_comparators(state, params):
    """Step 3's torque comparators on both motors' errors, and the conflict count; returns
    c_1 + c_2."""
    c_sum = 0.0
    errors = torque_errors(state, params)
    for k in range(2):
        c = _torque_comparator(state[S_C_T + k], errors[k], params[P_T_BAND])
        state[S_C_T + k] = c
        c_sum += c
    count_conflict(state)
    return c_sum


@jit
def dtc_comparators(state, params, psi_mag):
    """Step 3 and 4: flux state of the regulated flux of magnitude ``psi_mag``, torque states,
    the combined torque state."""
    e_phi = params[P_PSI_REF] - psi_mag
    if e_phi >= params[P_PSI_BAND]:
        state[S_C_PHI] = 1.0
    elif e_phi <= -params[P_PSI_BAND]:
        state[S_C_PHI] = 0.0
    c_sum = torque_comparators(state, params)
    combined = 1.0 if c_sum > 0.0 else (-1.0 if c_sum < 0.0 else 0.0)
    state[S_C_T_COMBINED] = combined
    return int(state[S_C_PHI]), int(combined)


@jit_inline
def _leg_error(s_old, s_new, i):
    """d - s of a leg that commutates from ``s_old`` to ``s_new`` with current ``i``: the
    plant's blanking error per unit of blanking (ev_common.switching.blanking_error)."""
    return blanking_error(s_new, i, 1.0) if s_old != s_new else 0.0


@jit_inline
def dead_time_feedforward(state, params, meas, vector):
    """Dead-time compensation of the estimator (``estimator_dead_time_s`` t_d > 0; module
    docstring, step 1): the volt-seconds the inverter's blanking will take from the coming
    period when vector ``vector`` follows the one applied now, added to both motors' flux
    estimates at once. A leg that commutates to state s with leg current i (both motors',
    measured now) is held by its diode for t_d: its pole gains t_d V_dc (d - s), d = 0 for
    i > 0 and 1 for i < 0 (none when the current follows at once, d = s, or is zero); the
    alpha-beta share of the three poles' errors is what both motors' fluxes lose or gain
    (ev_plant.inverter.blanked_leg is the plant's side of the same closed form)."""
    t_d = params[P_DEAD]
    old = int(state[S_VECTOR])
    if t_d <= 0.0 or state[S_STARTED] == 0.0 or old == vector:
        return
    i_a = meas[MS_MOTOR] + meas[MS_MOTOR + 4]
    i_b = meas[MS_MOTOR + 1] + meas[MS_MOTOR + 5]
    i_c = meas[MS_MOTOR + 2] + meas[MS_MOTOR + 6]
    v_s = t_d * meas[MS_VDC]
    e_a = _leg_error(VECTOR_SWITCHES[old, 0], VECTOR_SWITCHES[vector, 0], i_a) * v_s
    e_b = _leg_error(VECTOR_SWITCHES[old, 1], VECTOR_SWITCHES[vector, 1], i_b) * v_s
    e_c = _leg_error(VECTOR_SWITCHES[old, 2], VECTOR_SWITCHES[vector, 2], i_c) * v_s
    d_alpha = (2.0 * e_a - e_b - e_c) / 3.0
    d_beta = (e_b - e_c) / math.sqrt(3.0)
    for k in range(2):
        state[S_PSI + 2 * k] += d_alpha
        state[S_PSI + 2 * k + 1] += d_beta


@jit
def predicted_peak_current(state, params, meas, vector):
    """max_k |i_k'| (A): the larger motor current at the end of the period in which vector
    ``vector`` will be applied, i_k' = i_k + Ts / (sigma L_s) (v - R_s i_k - e_k) from the
    currents in ``meas`` and the back-EMF of the last period (step 6); with a sample delay,
    after the committed vector's period first."""
    ts = params[P_TS]
    rs = params[P_RS]
    g = ts / (params[P_LS] - params[P_LM] * params[P_LM] / params[P_LR])
    v_dc = meas[MS_VDC]
    delayed = params[P_DELAY] != 0.0
    v0_a, v0_b = vector_voltage(int(state[S_VECTOR]), v_dc)
    v_a, v_b = vector_voltage(vector, v_dc)
    peak = 0.0
    for k in range(2):
        base = MS_MOTOR + 4 * k
        i_a, i_b = clarke(meas[base], meas[base + 1], meas[base + 2])
        e_a, e_b = state[S_EMF + 2 * k], state[S_EMF + 2 * k + 1]
        if delayed:
            i_a, i_b = (i_a + g * (v0_a - rs * i_a - e_a), i_b + g * (v0_b - rs * i_b - e_b))
        i_a, i_b = i_a + g * (v_a - rs * i_a - e_a), i_b + g * (v_b - rs * i_b - e_b)
        peak = max(peak, i_a * i_a + i_b * i_b)
    return math.sqrt(peak)


@jit_inline
def _ring(a, b):
    """How far vector ``b``'s voltage lies from vector ``a``'s on the hexagon: 0 the same,
    1 a zero and an active one or two neighbours, 2 two apart, 3 opposite (0..7 each)."""
    za = a == 0 or a == 7
    zb = b == 0 or b == 7
    if za and zb:
        return 0
    if za or zb:
        return 1
    d = abs(a - b) % 6
    return min(d, 6 - d)


@jit
def current_limit_override(state, params, meas, vector):
    """Step 6's vector override, with a limit only (``current_limit_a`` > 0: the caller,
    :func:`apply_vector`, checks): ``vector``, or when its predicted peak current
    (:func:`predicted_peak_current`) passes the limit, a vector whose prediction stays within
    it: first one that moves the regulated flux (:func:`controlled_flux`) toward its
    reference, or holds it (a zero vector), then the nearest to ``vector`` on the voltage
    hexagon (:func:`_ring`), the zero vector first among equals, then the lower prediction;
    when none stays within, the vector of the least predicted peak. The flux rule matters
    when regenerating: the back-EMF then drives the current up under a zero vector, and the
    active vector that lowers it most is one that takes the flux down. The zero vector is V0
    or V7, whichever is one leg or none away from the present vector."""
    limit = params[P_I_LIMIT]
    if state[S_STARTED] == 0.0:
        return vector
    if predicted_peak_current(state, params, meas, vector) <= limit:
        return vector
    now = int(state[S_VECTOR])
    ones = VECTOR_SWITCHES[now, 0] + VECTOR_SWITCHES[now, 1] + VECTOR_SWITCHES[now, 2]
    zero = 0 if ones <= 1 else 7
    m = int(state[S_MASTER]) if params[P_MASTER_MODE] != MEAN_MODE else 0
    psi_a, psi_b, psi_mag = controlled_flux(state, params, m)
    up = psi_mag < params[P_PSI_REF]
    best, best_key, least, least_peak = zero, 1e9, zero, 1e300
    for c in range(7):
        v = zero if c == 0 else c
        peak = predicted_peak_current(state, params, meas, v)
        if peak < least_peak:
            least, least_peak = v, peak
        if peak <= limit:
            v_a, v_b = vector_voltage(v, 1.0)
            wrong = c != 0 and ((v_a * psi_a + v_b * psi_b > 0.0) != up)
            # the flux's direction first, then the ring, then the zero vector, then the peak
            key = (16.0 * wrong + 4.0 * _ring(vector, v) + (0.0 if c == 0 else 1.0)
                   + peak / (peak + limit))
            if key < best_key:
                best, best_key = v, key
    chosen = best if best_key < 1e9 else least
    if chosen != vector:
        state[S_OVERRIDES] += 1.0
    return chosen


@jit
def apply_vector(state, params, meas, vector, out):
    """Write vector ``vector``'s switch states into ``out`` (or, past the current limit, the
    override's, :func:`current_limit_override`); remember it for step 1, with the dead time it
    will cost (:func:`dead_time_feedforward`)."""
    # the option's check here, not in the callee: the paper's law pays no call for it
    if params[P_I_LIMIT] > 0.0:
        vector = current_limit_override(state, params, meas, vector)
    dead_time_feedforward(state, params, meas, vector)
    state[S_VECTOR_PREV] = state[S_VECTOR]
    out[0] = VECTOR_SWITCHES[vector, 0]
    out[1] = VECTOR_SWITCHES[vector, 1]
    out[2] = VECTOR_SWITCHES[vector, 2]
    state[S_VECTOR] = vector


@jit
def dtc_law(state, params, table, meas, out):
    """Conventional two-motor DTC with VMSC (module docstring); the kernel's law contract."""
    dtc_estimate(state, params, meas)
    master = vmsc_master(state, params)
    psi_a, psi_b, psi_mag = controlled_flux(state, params, master)
    c_phi, c_t = dtc_comparators(state, params, psi_mag)
    sector = sector_of(psi_a, psi_b)
    state[S_SECTOR] = sector
    apply_vector(state, params, meas, SWITCHING_TABLE[c_phi, c_t + 1, sector - 1], out)


def pack_dtc_params(p: DtcParams, ts_s: float, master_mode: int | None = None) -> np.ndarray:
    """The law's parameter vector (layout ``P_*``) with zero torque references; the master
    mode of ``p.master_strategy`` unless ``master_mode`` (MASTER_MODES' values) overrides it."""
    if master_mode is None:
        master_mode = MASTER_MODES[p.master_strategy]
    if master_mode not in MASTER_MODES.values():
        raise ValueError(f'master_mode must be one of {MASTER_MODES}, got {master_mode!r}')
    params = np.zeros(N_PARAMS)
    params[P_PSI_REF] = p.flux_reference_wb
    params[P_PSI_BAND] = p.flux_band_wb
    params[P_T_BAND] = p.torque_band_n_m
    params[P_RS] = p.r_s_ohm
    params[P_POLE_PAIRS] = p.pole_pairs
    params[P_TS] = ts_s
    params[P_LEAK] = p.estimator_leak_rad_per_s
    params[P_GUARD] = p.master_guard_n_m
    params[P_DWELL] = round(p.master_dwell_s / ts_s)
    params[P_MASTER_MODE] = master_mode
    params[P_V_DROP] = p.estimator_device_threshold_v
    params[P_R_DROP] = p.estimator_device_slope_ohm
    params[P_KNEE] = p.estimator_device_knee_a
    params[P_CROSSOVER] = p.estimator_crossover_rad_per_s
    params[P_RR] = p.r_r_ohm
    params[P_LS] = p.l_s_h
    params[P_LR] = p.l_r_h
    params[P_LM] = p.l_m_h
    params[P_DEAD] = p.estimator_dead_time_s
    params[P_DELAY] = p.sample_delay_periods
    params[P_I_LIMIT] = p.current_limit_a
    params[P_DERATE_START] = p.winding_derating_start_degc
    params[P_DERATE_SPAN] = p.winding_derating_span_k
    params[P_J_START] = p.junction_derating_start_degc
    params[P_J_SPAN] = p.junction_derating_span_k
    return params


#: Parameter names of a DTC-family law with a table (DTFC, DTNC): DTC's and the table CRC.
TABLE_PARAM_NAMES = PARAM_NAMES + ('table_crc32',)


def dtc_family(fn, p: DtcParams, ts_s: float, master_mode: int | None,
               table: np.ndarray) -> SwitchingLaw:
    """A fresh law ``fn`` with DTC's estimator, flux and VMSC parameters, the state layout of
    DTC and a constant ``table`` whose CRC-32 is appended as the last parameter."""
    params = np.append(pack_dtc_params(p, ts_s, master_mode), table_crc32(table))
    return SwitchingLaw(fn, params, np.zeros(N_STATE), table)


def dtc(p: DtcParams, ts_s: float, master_mode: int | None = None) -> SwitchingLaw:
    """A fresh conventional-DTC law (estimates start at zero flux, as the plant does)."""
    return SwitchingLaw(dtc_law, pack_dtc_params(p, ts_s, master_mode), np.zeros(N_STATE))
