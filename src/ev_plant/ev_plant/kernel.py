"""The batched plant kernel: one compiled call advances the whole plant by one control tick.

A tick is ``n_periods`` switching periods of length ``ts``. At the start of each period the two
switching laws (one per inverter, pluggable compiled functions with explicit state) see what
their controller could measure (phase currents, rotor speeds, DC-bus voltage, time) and choose
their inverter's switching state, which is then held for the period while the plant is
integrated by ``n_sub`` classical RK4 substeps of h = ts / n_sub. The kernel writes one sample
row per period (layout ``SAMPLE_FIELDS``) for ripple analysis.

A switching law is any ``numba.njit`` function

    law(state: float64[:], params: float64[:], table: float64[:], meas: float64[:],
        out: int64[3]) -> None

that writes (S_a, S_b, S_c) into ``out`` and may update its own ``state``; ``table`` is its
constant data (fuzzy surfaces, network weights); ``meas`` has the layout ``MS_*`` of
:mod:`ev_plant.layout` (contract: :mod:`ev_common.switching`). The same function runs
unchanged in a controller process (switching exchange mode) and inside this kernel (tick mode).
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit, jit_inline, jit_law_host, jit_nrt
from ev_plant.battery import dc_bus_derivative, open_circuit_voltage
from ev_plant.inverter import (
    blanked_inverter,
    blanking_error,
    book_leg_losses,
    book_open_leg,
    dc_current,
    hold_leg,
    inverter_voltage,
    open_inverter,
    phase_currents,
    vector_index,
)
from ev_plant.layout import (  # noqa: F401  (N_WORK, WK_N re-exported)
    AY_FILT,
    E_BRAKE,
    E_EXT,
    E_FE,
    E_FRICTION,
    E_GRADE,
    E_INV_COND,
    E_INV_SW,
    E_ROAD,
    E_TERM_IN,
    E_TERM_MARK,
    E_TERM_NET,
    E_TERM_OUT,
    E_TYRE,
    GATES_OFF,
    MP_J,
    MP_LM,
    MP_LR,
    MP_LS,
    MP_P,
    MP_SAT_N,
    MS_MOTOR,
    MS_T,
    MS_TJ,
    MS_TRIP,
    MS_TW,
    MS_VDC,
    MS_VDC_MEAN,
    N_COMM,
    N_INTEGRATED,
    N_MEAS,
    N_STAGE,
    N_WORK,
    OMEGA_W,
    P_FE,
    P_FE_M,
    P_SW,
    PSI,
    Q_DC,
    Q_VC,
    SM_I_ALPHA,
    SM_I_BETA,
    SM_I_DC,
    SM_I_DC_MEAN,
    SM_OMEGA_M,
    SM_PSI_ALPHA,
    SM_PSI_BETA,
    SM_PSI_S,
    SM_T,
    SM_TORQUE,
    SM_VDC,
    SM_VECTOR,
    SOC,
    TH_FE,
    TH_LEG_DIODE,
    TH_LEG_IGBT,
    TH_W,
    TRIP_CAUSE,
    V_C,
    V_DC_MEAN,
    VP_C_DC,
    VP_GEAR,
    VP_INV_ON,
    VP_INV_TD,
    VP_IZ,
    VP_MASS,
    VP_PROT_ON,
    VP_PROT_SUB,
    VX,
    VY,
    WK_B,
    WK_I,
    WK_N,
    YAW_RATE,
)
from ev_plant.mechanics import shafts_derivative, vehicle_derivative, wheel_inertia
from ev_plant.motor import currents, iron_loss_power, main_field_energy, motors_derivative
from ev_plant.motor_thermal import thermal_tick
from ev_plant.power_thermal import power_thermal_tick
from ev_plant.protection import check_junctions, check_substep


@jit_inline
def motor_currents(x, mp, wk):
    """Stator and rotor currents of all four motors from the state, into ``wk[WK_I:]``."""
    for m in range(4):
        b = PSI + 4 * m
        isa, isb, ira, irb = currents(x[b], x[b + 1], x[b + 2], x[b + 3], mp[m])
        wk[WK_I + 4 * m] = isa
        wk[WK_I + 4 * m + 1] = isb
        wk[WK_I + 4 * m + 2] = ira
        wk[WK_I + 4 * m + 3] = irb


@jit_inline
def bus(x, sw, vp, soc_bp, ocv_v, wk):
    """The inverters' DC currents and the bus voltage for vector ``sw``, from currents in ``wk``.

    Returns (i_dc_left, i_dc_right, v_dc, ocv); v_dc is the DC-link capacitor's voltage.
    """
    i_dc_l = dc_current(sw[0], sw[1], sw[2], wk[WK_I + 0], wk[WK_I + 1], wk[WK_I + 8],
                        wk[WK_I + 9])
    i_dc_r = dc_current(sw[3], sw[4], sw[5], wk[WK_I + 4], wk[WK_I + 5], wk[WK_I + 12],
                        wk[WK_I + 13])
    ocv = open_circuit_voltage(x[SOC], soc_bp, ocv_v)
    return i_dc_l, i_dc_r, x[V_C], ocv


@jit
def electrical_outputs(x, sw, mp, vp, soc_bp, ocv_v, wk):
    """Currents of all motors (into ``wk``), then :func:`bus`: (i_dc_l, i_dc_r, v_dc, ocv)."""
    motor_currents(x, mp, wk)
    return bus(x, sw, vp, soc_bp, ocv_v, wk)


@jit
def derivative(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, dx, wk):
    """dx/dt of the whole plant (layout of :mod:`ev_plant.layout`) for switching state ``sw``:
    the parts' own derivatives, each in its module and inlined here by the compiler
    (ev_plant.inverter.inverter_voltage, ev_plant.motor.motors_derivative,
    ev_plant.mechanics.shafts_derivative or vehicle_derivative, ev_plant.battery.
    dc_bus_derivative), joined by the currents they share (``wk``) and the powers they return.

    Besides the physical states it integrates the energy counters, so that the energy balance
    battery = losses + work + stored-energy change can be checked on the result. The devices'
    drops are those held for the period in ``wk[WK_D:]`` (ev_plant.inverter.held_drop; a
    period's start holds them: :func:`_apply_law_output`, :func:`hold_device_drops`).
    """
    i_dc_l, i_dc_r, v_dc, ocv = electrical_outputs(x, sw, mp, vp, soc_bp, ocv_v, wk)
    # each inverter's leg currents are the sums of its two motors' (fl + rl, fr + rr)
    ial, ibl = wk[WK_I] + wk[WK_I + 8], wk[WK_I + 1] + wk[WK_I + 9]
    iar, ibr = wk[WK_I + 4] + wk[WK_I + 12], wk[WK_I + 5] + wk[WK_I + 13]
    # each side: gates off after a trip (its diodes), blanked with a dead time, or ideal
    # or lossy switches
    if x[GATES_OFF] > 0.0:
        val, vbl, p_l, i_dc_l = open_inverter(v_dc, ial, ibl, vp, wk, 0)
    elif vp[VP_INV_TD] > 0.0:
        val, vbl, p_l, i_dc_l = blanked_inverter(sw[0], sw[1], sw[2], wk[WK_B], wk[WK_B + 1],
                                                 wk[WK_B + 2], v_dc, ial, ibl, wk, 0)
    else:
        val, vbl, p_l = inverter_voltage(sw[0], sw[1], sw[2], v_dc, ial, ibl, vp, wk, 0)
    if x[GATES_OFF + 1] > 0.0:
        var, vbr, p_r, i_dc_r = open_inverter(v_dc, iar, ibr, vp, wk, 1)
    elif vp[VP_INV_TD] > 0.0:
        var, vbr, p_r, i_dc_r = blanked_inverter(sw[3], sw[4], sw[5], wk[WK_B + 3],
                                                 wk[WK_B + 4], wk[WK_B + 5], v_dc, iar, ibr,
                                                 wk, 1)
    else:
        var, vbr, p_r = inverter_voltage(sw[3], sw[4], sw[5], v_dc, iar, ibr, vp, wk, 1)
    torque = motors_derivative(x, mp, vp, (val, vbl), (var, vbr), wk, dx)
    # body states (VX .. AY_FILT) stand still unless the vehicle branch sets them
    for k in range(VX, AY_FILT + 1):
        dx[k] = 0.0
    if vehicle_mode == 0:
        p_fric, p_brake, p_road, p_grade, p_tyre, p_ext = shafts_derivative(
            x, torque, mp, vp, road, dx)
    else:
        p_fric, p_brake, p_road, p_grade, p_tyre, p_ext = vehicle_derivative(
            x, torque, mp, vp, road, wk, dx)
    # the period's commutation energy is drawn from the DC link at constant power P_SW
    # and the motors' iron loss at constant power P_FE over the tick
    p_sw = x[P_SW] + x[P_SW + 1]
    dc_bus_derivative(x, ocv, i_dc_l, i_dc_r, p_sw + x[P_FE], vp, dx)
    dx[E_FRICTION] = p_fric
    dx[E_ROAD] = p_road
    dx[E_GRADE] = p_grade
    dx[E_TYRE] = p_tyre
    dx[Q_DC] = i_dc_l
    dx[Q_DC + 1] = i_dc_r
    dx[E_EXT] = p_ext
    dx[V_DC_MEAN] = 0.0
    dx[E_BRAKE] = p_brake
    dx[E_INV_COND] = p_l + p_r
    dx[E_INV_SW] = p_sw
    dx[P_SW] = 0.0
    dx[P_SW + 1] = 0.0
    dx[E_FE] = x[P_FE]
    dx[P_FE] = 0.0
    for m in range(4):
        dx[TH_FE + m] = 0.0


@jit_inline
def sync_stage_state(x, k):
    """The slots from N_INTEGRATED to N_STAGE, which the derivative reads but RK4 does not
    integrate (the devices' junction temperature segments, the gates of a tripped inverter),
    into RK4's stage state ``k[4]``, which :func:`rk4_step` fills below N_INTEGRATED only:
    after every change of them."""
    for i in range(N_INTEGRATED, N_STAGE):
        k[4, i] = x[i]


@jit
def rk4_step(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, h, k, wk):
    """One classical RK4 step of length h, in place; ``k`` is a (5, N_STAGE) work array. Only
    the slots below N_INTEGRATED are integrated (those above are set per tick or period, and
    the derivative reads none beyond N_STAGE)."""
    k1, k2, k3, k4, xs = k[0], k[1], k[2], k[3], k[4]
    derivative(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, k1, wk)
    for i in range(N_INTEGRATED):
        xs[i] = x[i] + 0.5 * h * k1[i]
    derivative(xs, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, k2, wk)
    for i in range(N_INTEGRATED):
        xs[i] = x[i] + 0.5 * h * k2[i]
    derivative(xs, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, k3, wk)
    for i in range(N_INTEGRATED):
        xs[i] = x[i] + h * k3[i]
    derivative(xs, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, k4, wk)
    for i in range(N_INTEGRATED):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@jit
def measure(x, sw, mp, vp, soc_bp, ocv_v, t, meas_l, meas_r, wk):
    """Fill each inverter's measurement vector (layout ``MS_*``) with the present vector ``sw``."""
    _il, _ir, v_dc, _ocv = electrical_outputs(x, sw, mp, vp, soc_bp, ocv_v, wk)
    gear = vp[VP_GEAR]
    for inv in range(2):
        meas = meas_l if inv == 0 else meas_r
        meas[MS_T] = t
        meas[MS_VDC] = v_dc
        meas[MS_VDC_MEAN] = x[V_DC_MEAN]
        t_j = x[TH_LEG_IGBT + 3 * inv]
        for leg in range(3):
            t_j = max(t_j, x[TH_LEG_IGBT + 3 * inv + leg], x[TH_LEG_DIODE + 3 * inv + leg])
        meas[MS_TJ] = t_j
        meas[MS_TRIP] = x[TRIP_CAUSE + inv]
        for k in range(2):
            m = inv + 2 * k
            ia, ib, ic = phase_currents(wk[WK_I + 4 * m], wk[WK_I + 4 * m + 1])
            base = MS_MOTOR + 4 * k
            meas[base] = ia
            meas[base + 1] = ib
            meas[base + 2] = ic
            meas[base + 3] = gear * x[OMEGA_W + m]
            meas[MS_TW + k] = x[TH_W + m]


@jit
def record(x, sw, mp, vp, soc_bp, ocv_v, t, row, wk):
    """Write one sample row (layout ``SM_*``) for state ``x`` with vector ``sw`` applied.

    ``wk`` must hold the currents of ``x`` (as :func:`measure` leaves them): only the DC side
    depends on the newly chosen vector.
    """
    i_dc_l, i_dc_r, v_dc, _ocv = bus(x, sw, vp, soc_bp, ocv_v, wk)
    row[SM_T] = t
    for m in range(4):
        b = PSI + 4 * m
        isa, isb = wk[WK_I + 4 * m], wk[WK_I + 4 * m + 1]
        row[SM_TORQUE + m] = 1.5 * mp[m, MP_P] * (x[b] * isb - x[b + 1] * isa)
        row[SM_PSI_S + m] = math.sqrt(x[b] * x[b] + x[b + 1] * x[b + 1])
        row[SM_PSI_ALPHA + m] = x[b]
        row[SM_PSI_BETA + m] = x[b + 1]
        row[SM_I_ALPHA + m] = isa
        row[SM_I_BETA + m] = isb
        row[SM_OMEGA_M + m] = vp[VP_GEAR] * x[OMEGA_W + m]
    row[SM_VECTOR] = vector_index(sw[0], sw[1], sw[2])
    row[SM_VECTOR + 1] = vector_index(sw[3], sw[4], sw[5])
    row[SM_I_DC] = i_dc_l
    row[SM_I_DC + 1] = i_dc_r
    row[SM_VDC] = v_dc


@jit
def hold_device_drops(x, sw, mp, vp, wk):
    """A period's start without laws: the currents of ``x`` into ``wk`` and, with the loss
    model, each leg's devices' lines about its current in switch states ``sw`` (open for a
    tripped inverter; ev_plant.inverter.hold_leg), what :func:`derivative` reads, as
    :func:`_apply_law_output` leaves it for a period of the laws."""
    motor_currents(x, mp, wk)
    if vp[VP_INV_ON] == 0.0:
        return
    for inv in range(2):
        legs = phase_currents(wk[WK_I + 4 * inv] + wk[WK_I + 4 * inv + 8],
                              wk[WK_I + 4 * inv + 1] + wk[WK_I + 4 * inv + 9])
        for j in range(3):
            s = -1 if x[GATES_OFF + inv] > 0.0 else sw[3 * inv + j]
            hold_leg(s, legs[j], vp, x, wk, 3 * inv + j)


@jit
def _apply_law_output(out, sw, offset, x, vp, wk, ts):
    """The law's switch states into ``sw``; each leg that changes is one commutation, whose
    switching energy (ev_plant.inverter.commutation_energy, with the leg's current from the
    currents :func:`measure` left in ``wk``) is drawn over the period as the inverter's P_SW,
    and whose dead time shifts the leg's mean state over the period by its blanking error
    (ev_common.switching.blanking_error, into ``wk[WK_B:]`` for blanked_inverter). With the
    loss model each leg's devices' curves are held for the period about that current
    (ev_plant.inverter.hold_leg) and its losses booked to them."""
    inv = offset // 3
    lossy = vp[VP_INV_ON] > 0.0
    e_sw = 0.0
    legs = (0.0, 0.0, 0.0)
    blank = vp[VP_INV_TD] / ts
    if lossy or blank > 0.0:
        # the leg currents of this inverter: the sums of its two motors' (layout INVERTER_MOTORS)
        legs = phase_currents(wk[WK_I + 4 * inv] + wk[WK_I + 4 * inv + 8],
                              wk[WK_I + 4 * inv + 1] + wk[WK_I + 4 * inv + 9])
    if x[GATES_OFF + inv] > 0.0:
        # tripped: the switches stay open whatever the law says (ev_plant.protection)
        for j in range(3):
            if out[j] != 0 and out[j] != 1:
                raise ValueError('switching law wrote a switch state other than 0 or 1')
            sw[offset + j] = 0
            wk[WK_B + offset + j] = 0.0
            if lossy:
                hold_leg(-1, legs[j], vp, x, wk, offset + j)
                book_open_leg(x, vp, wk, offset + j, legs[j], x[V_C], ts)
        return 0.0
    for j in range(3):
        if out[j] != 0 and out[j] != 1:
            raise ValueError('switching law wrote a switch state other than 0 or 1')
        wk[WK_B + offset + j] = 0.0
        if sw[offset + j] != out[j]:
            x[N_COMM + offset + j] += 1.0
            if blank > 0.0:
                wk[WK_B + offset + j] = blanking_error(out[j], legs[j], blank)
        if lossy:
            # each device's share, for the junction temperatures (ev_plant.power_thermal)
            hold_leg(out[j], legs[j], vp, x, wk, offset + j)
            e_sw += book_leg_losses(x, vp, wk, offset + j, sw[offset + j], out[j], legs[j],
                                    abs(wk[WK_B + offset + j]), x[V_C], ts)
        sw[offset + j] = out[j]
    return e_sw


@jit
def tick_iron_loss(x, mp, tc):
    """The four motors' iron loss (W) for the tick that starts in state ``x``
    (ev_plant.motor.iron_loss_power), with each motor's stator frequency taken as the change of
    its stator-flux angle over the tick that just ended, f = |wrap(theta - theta_prev)| /
    (2 pi tc): the fundamental, free of the switching ripple (within a period the flux's own
    speed jumps with every vector, and a period-by-period estimate would count its back and
    forth as frequency; the rotor flux's speed, smooth otherwise, is undefined in the leakage
    states of a stalled machine, |psi_r| << |psi_s|). Unambiguous below 1 / (2 tc) = 500 Hz at
    tc = 1 ms. Updates the angles (TH_FE) and each motor's share (P_FE_M)."""
    p = 0.0
    for m in range(4):
        b = PSI + 4 * m
        theta = math.atan2(x[b + 1], x[b])
        d = theta - x[TH_FE + m]
        if d > math.pi:
            d -= 2.0 * math.pi
        elif d < -math.pi:
            d += 2.0 * math.pi
        x[TH_FE + m] = theta
        p_m = iron_loss_power(x[b], x[b + 1], d / (2.0 * math.pi * tc), mp[m])
        x[P_FE_M + m] = p_m
        p += p_m
    return p


@jit
def meter_tick(x):
    """End of a control tick: the tick's net terminal energy counts as drawn or returned (a
    battery management system's metering: the power averaged over the tick decides, so the
    DC-link ripple inside a switching period is not counted both ways)."""
    d = x[E_TERM_NET] - x[E_TERM_MARK]
    if d > 0.0:
        x[E_TERM_OUT] += d
    else:
        x[E_TERM_IN] -= d
    x[E_TERM_MARK] = x[E_TERM_NET]


@jit_law_host
def advance_tick(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, period0, n_periods, n_sub,
                 ts, periods_per_tick, law_l, state_l, params_l, table_l, law_r, state_r,
                 params_r, table_r, samples):
    """Advance the plant by ``n_periods`` switching periods, in place.

    ``x`` state (N_STATE), ``sw`` switching state (6: left S_a S_b S_c, right S_a S_b S_c), held
    from the previous period until the laws choose anew. ``period0`` is the index of the first
    period (time = index * ts, so that time carries no accumulated rounding). ``samples`` gets
    ``n_periods`` rows of N_SAMPLE columns. The terminal energy is metered (:func:`meter_tick`)
    after every period that ends a control tick of ``periods_per_tick`` periods, counted from
    period 0, so a tick advanced period by period (switching exchange mode) meters alike.
    Returns True when the end state is finite.
    """
    h = ts / n_sub
    k = np.zeros((5, N_STAGE))
    wk = np.zeros(N_WORK)
    meas_l = np.empty(N_MEAS)
    meas_r = np.empty(N_MEAS)
    out = np.zeros(3, dtype=np.int64)
    sync_stage_state(x, k)
    for j in range(n_periods):
        t = (period0 + j) * ts
        if (period0 + j) % periods_per_tick == 0:
            if period0 + j > 0:
                # the motors' and the devices' temperatures after the tick that just ended,
                # with its losses
                thermal_tick(x, mp, periods_per_tick * ts)
                power_thermal_tick(x, vp, periods_per_tick * ts)
                if vp[VP_PROT_ON] > 0.0:
                    check_junctions(x, vp, t)
                sync_stage_state(x, k)
            x[P_FE] = tick_iron_loss(x, mp, periods_per_tick * ts)
        measure(x, sw, mp, vp, soc_bp, ocv_v, t, meas_l, meas_r, wk)
        law_l(state_l, params_l, table_l, meas_l, out)
        x[P_SW] = _apply_law_output(out, sw, 0, x, vp, wk, ts) / ts
        law_r(state_r, params_r, table_r, meas_r, out)
        x[P_SW + 1] = _apply_law_output(out, sw, 3, x, vp, wk, ts) / ts
        row = samples[j]
        record(x, sw, mp, vp, soc_bp, ocv_v, t, row, wk)
        q_l, q_r, q_v = x[Q_DC], x[Q_DC + 1], x[Q_VC]
        # one call site of rk4_step, so that the compiler inlines it (two cost ~25 %)
        n_s = n_sub
        h_s = h
        if x[GATES_OFF] + x[GATES_OFF + 1] > 0.0:
            # an inverter's gates are off: finer substeps for its diodes' band
            n_s = n_sub * int(vp[VP_PROT_SUB])
            h_s = h / vp[VP_PROT_SUB]
        for s in range(n_s):
            rk4_step(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, h_s, k, wk)
            if vp[VP_PROT_ON] > 0.0 and check_substep(x, mp, vp, t + (s + 1) * h_s):
                sync_stage_state(x, k)
        i_mean_l = (x[Q_DC] - q_l) / ts
        i_mean_r = (x[Q_DC + 1] - q_r) / ts
        row[SM_I_DC_MEAN] = i_mean_l
        row[SM_I_DC_MEAN + 1] = i_mean_r
        x[V_DC_MEAN] = (x[Q_VC] - q_v) / ts
        if (period0 + j + 1) % periods_per_tick == 0:
            meter_tick(x)
    return np.all(np.isfinite(x))


@jit_nrt
def integrate_fixed_vector(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, h, n_steps):
    """RK4 with a fixed switching state for ``n_steps`` of ``h``: for mechanics-only studies."""
    k = np.zeros((5, N_STAGE))
    wk = np.zeros(N_WORK)
    sync_stage_state(x, k)
    for _i in range(n_steps):
        hold_device_drops(x, sw, mp, vp, wk)
        rk4_step(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, h, k, wk)



#: Layout of :func:`tick_outputs`: 4 motor torques (N m), magnetic and kinetic energy and the
#: body's share of the kinetic energy (J).
TO_TORQUE = 0
TO_MAGNETIC = 4
TO_KINETIC = 5
TO_KINETIC_BODY = 6
TO_DC_LINK = 7
N_TICK_OUT = 8


@jit
def tick_outputs(x, mp, vp, vehicle_mode, out):
    """What the plant publishes of state ``x`` besides the raw slots (layout ``TO_*``).

    T_m = 3/2 p (psi_s_alpha i_s_beta - psi_s_beta i_s_alpha);
    W_mag = 3/4 sum (psi_s . i_s + psi_r . i_r) (1/2 i^T L i with the 3/2 of alpha-beta); with
    a magnetising curve 3/2 (1/2 L_ls |i_s|^2 + 1/2 L_lr |i_r|^2 + int |i_m| d|psi_m|), the
    leakages' and the main path's field energy (ev_plant.motor.main_field_energy);
    W_kin = 1/2 J_eq sum w_i^2 (+ W_body = 1/2 m (vx^2 + vy^2) + 1/2 I_z r^2 in vehicle mode);
    W_C = 1/2 C v_C^2 in the DC link.
    """
    w_mag = 0.0
    w_kin = 0.0
    for m in range(4):
        b = PSI + 4 * m
        isa, isb, ira, irb = currents(x[b], x[b + 1], x[b + 2], x[b + 3], mp[m])
        out[TO_TORQUE + m] = 1.5 * mp[m, MP_P] * (x[b] * isb - x[b + 1] * isa)
        if mp[m, MP_SAT_N] > 0.0:
            ima, imb = isa + ira, isb + irb
            w_mag += 1.5 * (0.5 * (mp[m, MP_LS] - mp[m, MP_LM]) * (isa * isa + isb * isb)
                            + 0.5 * (mp[m, MP_LR] - mp[m, MP_LM]) * (ira * ira + irb * irb)
                            + main_field_energy(np.sqrt(ima * ima + imb * imb), mp[m]))
        else:
            w_mag += 0.75 * (x[b] * isa + x[b + 1] * isb + x[b + 2] * ira + x[b + 3] * irb)
        w = x[OMEGA_W + m]
        w_kin += 0.5 * wheel_inertia(vp, mp[m, MP_J]) * w * w
    w_body = 0.0
    if vehicle_mode != 0:
        w_body = 0.5 * vp[VP_MASS] * (x[VX] * x[VX] + x[VY] * x[VY]) \
            + 0.5 * vp[VP_IZ] * x[YAW_RATE] * x[YAW_RATE]
    out[TO_MAGNETIC] = w_mag
    out[TO_KINETIC] = w_kin + w_body
    out[TO_KINETIC_BODY] = w_body
    out[TO_DC_LINK] = 0.5 * vp[VP_C_DC] * x[V_C] * x[V_C]
