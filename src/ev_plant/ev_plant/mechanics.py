"""Mechanics: road load, tyres, normal loads and the 3-DOF body (paper eqs 1-19).

Axes are SAE: x forward, y right, z down, yaw rate r > 0 turning right, steering delta > 0
turning right (the paper's convention, section 2.2). Wheel i = fl, fr, rl, rr sits at
(x_i, y_i) = (l_f, -d/2), (l_f, d/2), (-l_r, -d/2), (-l_r, d/2).

Two modes (``SimParams.mechanics``):

``motor_only`` (the paper's assumption): each shaft sees J_eq d omega/dt = G T_e - G^2 f omega -
    T_load with T_load = R (F_rr + F_wind + F_g) / 4 evaluated at the wheel's own surface speed
    R omega (eqs 5-7, a quarter per wheel). The vehicle's mass is not reflected onto the shaft.

``vehicle``: wheels are coupled to the body through the tyres.
    - longitudinal slip (eq 18) lambda = (R omega - u) / max(|R omega|, |u|, v_floor), where u is
      the wheel centre's speed along the wheel; the floor v_floor keeps the slip finite at rest
      (no 1/v blow-up) and bounds the tyre's stiffness at low speed;
    - magic formula (eq 19) F_x = mu(lambda) N with per-wheel coefficients (road input);
    - lateral force (eqs 14-17) F_y = -C_alpha alpha, alpha = atan(w / max(|u|, v_floor)) from
      the wheel's lateral speed w (equal to eq 16/17 at speed, zero at rest), saturated smoothly
      at the friction limit: F_y = -D N s(C_alpha alpha / (D N)) with the same smooth sign s;
    - normal loads with grade and load transfer (eqs 12-13, rewritten so the four loads sum to
      M g cos(grade); the paper's eq 12/13 indexing is inconsistent), driven by the body's
      accelerations through a first-order lag (time constant tau) that stands in for pitch and
      roll dynamics and breaks the algebraic loop N -> F_x -> a_x -> N;
    - body (eqs 1-3 in their general form, valid at any speed):
      M (dv_x/dt - v_y r) = sum F_x,body - F_rr - F_wind - F_g
      M (dv_y/dt + v_x r) = sum F_y,body
      I_z dr/dt = sum (x_i F_y,i - y_i F_x,i)
      with F_rr = C_rr M g cos(alpha) s(v_x / v_roll) (eq 5), s(z) = z / sqrt(1 + z^2) a smooth
      sign, so that a car at rest feels no rolling force and the force is full within a few
      v_roll, F_wind = 0.5 rho A C_d (v_x - v_w)|v_x - v_w| (eq 6), F_g = M g sin(alpha)
      (eq 7);
    - wheels: J_eq d omega/dt = G T_e - G^2 f omega - R F_x + T_ext - T_brake.

In both modes the friction brake of a wheel applies T_brake = T_b s(omega / omega_b) against
the rotation (T_b the commanded brake torque, omega_b ``brake_speed_scale_rad_per_s``), and its
power T_brake omega >= 0 is a loss.

J_eq = J_wheel + G^2 J_motor is the inertia at the wheel for a gear ratio G (1 for in-wheel
direct drive, the paper's layout).
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit, jit_inline
from ev_plant.layout import (
    AX_FILT,
    AY_FILT,
    DEV_TEMPS,
    DISTANCE,
    HEADING,
    MP_F,
    MP_J,
    MP_RW,
    N_GRID,
    N_VP,
    OMEGA_W,
    POS_X,
    POS_Y,
    RD_BRAKE,
    RD_COS_GRADE,
    RD_COS_STEER,
    RD_EXT_TORQUE,
    RD_SIN_GRADE,
    RD_SIN_STEER,
    RD_TYRE,
    RD_WIND,
    VP_AREA,
    VP_BRAKE_W,
    VP_C_DC,
    VP_CAP_AS,
    VP_CD,
    VP_CF,
    VP_CR,
    VP_CRR,
    VP_DEV_DIODE,
    VP_DEV_EOFF,
    VP_DEV_EON,
    VP_DEV_ERR,
    VP_DEV_GRID_I,
    VP_DEV_GRID_INV,
    VP_DEV_IGBT,
    VP_DEV_INV_ITOP,
    VP_DEV_ITOP,
    VP_DEV_VTEST,
    VP_GEAR,
    VP_HCG,
    VP_INV_CURVES,
    VP_INV_EOFF,
    VP_INV_EON,
    VP_INV_EREC,
    VP_INV_IREF,
    VP_INV_ON,
    VP_INV_RCE,
    VP_INV_RF,
    VP_INV_TD,
    VP_INV_VCE0,
    VP_INV_VF0,
    VP_INV_VREF,
    VP_IZ,
    VP_JW,
    VP_L,
    VP_LF,
    VP_MASS,
    VP_RB,
    VP_RHO,
    VP_TAU_LT,
    VP_TRACK,
    VP_V_FLOOR,
    VP_V_ROLL,
    VX,
    VY,
    WK_N,
    YAW_RATE,
)
from ev_plant.params import (
    GRAVITY_M_PER_S2,
    BatteryParams,
    InverterLossParams,
    InverterThermalParams,
    VehicleParams,
)
from ev_plant.power_thermal import pack_power_thermal

G = GRAVITY_M_PER_S2

#: Magic-formula coefficients (B, C, D, E) of common surfaces (Pacejka-type fits; docs/plant.md).
SURFACES = {
    'dry': (10.0, 1.9, 1.0, 0.97),
    'wet': (12.0, 2.3, 0.82, 1.0),
    'snow': (5.0, 2.0, 0.3, 1.0),
    'ice': (4.0, 2.0, 0.1, 1.0),
}


def pack_vehicle(v: VehicleParams, b: BatteryParams, inv: InverterLossParams,
                 inv_th: InverterThermalParams = InverterThermalParams()) -> np.ndarray:
    """Vehicle (and battery and inverter-loss scalar) parameter vector for the kernel (layout
    ``VP_*``)."""
    p = np.zeros(N_VP)
    p[VP_MASS], p[VP_IZ] = v.mass_kg, v.yaw_inertia_kg_m2
    p[VP_JW], p[VP_GEAR] = v.wheel_inertia_kg_m2, v.gear_ratio
    p[VP_AREA], p[VP_CD], p[VP_CRR] = v.frontal_area_m2, v.drag_coefficient, \
        v.rolling_resistance_coefficient
    p[VP_RHO], p[VP_L], p[VP_TRACK] = v.air_density_kg_per_m3, v.wheelbase_m, v.track_width_m
    p[VP_LF], p[VP_HCG] = v.cg_to_front_axle_m, v.cg_height_m
    p[VP_CF], p[VP_CR] = v.cornering_stiffness_front_n_per_rad, \
        v.cornering_stiffness_rear_n_per_rad
    p[VP_TAU_LT] = v.load_transfer_time_constant_s
    p[VP_V_ROLL], p[VP_V_FLOOR] = v.rolling_resistance_speed_scale_m_per_s, \
        v.slip_speed_floor_m_per_s
    p[VP_RB], p[VP_CAP_AS] = b.r_internal_ohm, b.capacity_ah * 3600.0
    p[VP_BRAKE_W] = v.brake_speed_scale_rad_per_s
    p[VP_C_DC] = b.dc_link_capacitance_f
    p[VP_INV_VCE0], p[VP_INV_RCE] = inv.igbt_threshold_v, inv.igbt_slope_ohm
    p[VP_INV_VF0], p[VP_INV_RF] = inv.diode_threshold_v, inv.diode_slope_ohm
    p[VP_INV_EON], p[VP_INV_EOFF] = inv.turn_on_energy_j, inv.turn_off_energy_j
    p[VP_INV_EREC] = inv.recovery_energy_j
    p[VP_INV_IREF], p[VP_INV_VREF] = inv.reference_current_a, inv.reference_voltage_v
    p[VP_INV_ON] = 0.0 if inv.lossless else 1.0
    p[VP_INV_TD] = inv.dead_time_s
    if inv.part:
        pack_device_curves(inv, p)
    pack_power_thermal(inv, inv_th, p)
    return p


def pack_device_curves(inv: InverterLossParams, p: np.ndarray) -> None:
    """The part's curves on the kernel's current grid (layout ``VP_DEV_*``): N_GRID points
    from 0 to 4 I_nom on a square law (a leg's current stays within it but in a fault: beyond,
    the kernel continues the last grid segment), the drops at each of the data's junction
    temperatures (the kernel interpolates between them at each device's T_j; one
    temperature: its curve twice)."""
    from ev_plant.devices import drop_curve, energy_curve, load_part
    part = load_part(inv.part)
    top = 4.0 * part.i_nom_a
    grid = top * (np.arange(N_GRID) / (N_GRID - 1)) ** 2
    p[VP_INV_CURVES] = 1.0
    p[VP_DEV_ITOP] = top
    p[VP_DEV_INV_ITOP] = 1.0 / top
    p[VP_DEV_GRID_I:VP_DEV_GRID_I + N_GRID] = grid
    p[VP_DEV_GRID_INV:VP_DEV_GRID_INV + N_GRID - 1] = 1.0 / np.diff(grid)
    p[VP_DEV_VTEST] = part.e_on.v_test_v
    for base, curves in ((VP_DEV_IGBT, part.igbt_channel), (VP_DEV_DIODE, part.diode_channel)):
        tables = [drop_curve((c,), c.t_j_degc, grid) for c in curves][:DEV_TEMPS]
        if len(tables) == 1:
            tables.append(tables[0])
        for k, table in enumerate(tables):
            p[base + k * N_GRID:base + (k + 1) * N_GRID] = table
    # E_on and E_rr at the diode's recovery share one test voltage in the data; E_off too
    for base, curve in ((VP_DEV_EON, part.e_on), (VP_DEV_EOFF, part.e_off),
                        (VP_DEV_ERR, part.e_rr)):
        if curve.v_test_v != part.e_on.v_test_v:
            raise ValueError(f'{inv.part}: the switching energies are at different test '
                             'voltages; the plant scales them with one')
        p[base:base + N_GRID] = energy_curve(curve, grid)


@jit
def magic_formula(lam, b, c, d, e):
    """Friction coefficient mu(lambda) (eq 19): D sin(C atan(B l - E (B l - atan(B l))))."""
    bl = b * lam
    return d * math.sin(c * math.atan(bl - e * (bl - math.atan(bl))))


@jit
def longitudinal_slip(surface_speed, u, v_floor):
    """Slip ratio (eq 18): (R omega - u) / max(|R omega|, |u|, v_floor)."""
    den = max(abs(surface_speed), abs(u), v_floor)
    return (surface_speed - u) / den


@jit
def smooth_sign(z):
    """z / sqrt(1 + z^2): odd, slope 1 at 0, tends to +-1; a cheaper tanh."""
    return z / math.sqrt(1.0 + z * z)


@jit
def road_load(v, cos_grade, sin_grade, wind, vp):
    """(F_rr, F_wind, F_g) in N at speed v (eqs 5-7), for the whole car."""
    m = vp[VP_MASS]
    f_rr = vp[VP_CRR] * m * G * cos_grade * smooth_sign(v / vp[VP_V_ROLL])
    rel = v - wind
    f_wind = 0.5 * vp[VP_RHO] * vp[VP_AREA] * vp[VP_CD] * rel * abs(rel)
    f_g = m * G * sin_grade
    return f_rr, f_wind, f_g


@jit
def normal_loads(ax, ay, cos_grade, sin_grade, vp, out):
    """Normal load of each wheel (N) into ``out`` (fl, fr, rl, rr); returns nothing.

    Axles: N_f = M g (l_r cos a - h sin a) / L - M a_x h / L,
           N_r = M g (l_f cos a + h sin a) / L + M a_x h / L;
    each axle splits in halves, then lateral transfer M a_y h / d times the axle's share
    (l_r / L front, l_f / L rear) moves load to the left wheels when a_y > 0 (right turn).
    A wheel that would lift gets zero load.
    """
    m, wb, lf, h, d = vp[VP_MASS], vp[VP_L], vp[VP_LF], vp[VP_HCG], vp[VP_TRACK]
    lr = wb - lf
    ca, sa = cos_grade, sin_grade
    n_f = m * G * (lr * ca - h * sa) / wb - m * ax * h / wb
    n_r = m * G * (lf * ca + h * sa) / wb + m * ax * h / wb
    lat_f = m * ay * h / d * (lr / wb)
    lat_r = m * ay * h / d * (lf / wb)
    out[0] = max(0.5 * n_f + lat_f, 0.0)
    out[1] = max(0.5 * n_f - lat_f, 0.0)
    out[2] = max(0.5 * n_r + lat_r, 0.0)
    out[3] = max(0.5 * n_r - lat_r, 0.0)


@jit
def wheel_inertia(vp, j_motor):
    """J_eq = J_wheel + G^2 J_motor (kg m^2), inertia seen at the wheel."""
    return vp[VP_JW] + vp[VP_GEAR] ** 2 * j_motor


@jit_inline
def shafts_derivative(x, torque, mp, vp, road, dx):
    """dx/dt of the four shafts in ``motor_only`` mode (module docstring): J_eq d omega/dt =
    G T_e - G^2 f omega - T_load + T_ext - T_brake, a quarter of the road load per wheel at its
    own surface speed, ``torque`` the motors' (N m). Writes the wheel speeds' and the mean
    surface speed's derivatives. Returns the powers (W) of viscous friction, friction brakes,
    rolling and aero drag, grade, tyre slip (none here) and the external torques."""
    cg, sg, wind = road[RD_COS_GRADE], road[RD_SIN_GRADE], road[RD_WIND]
    gear = vp[VP_GEAR]
    w_brake = vp[VP_BRAKE_W]
    p_fric = p_brake = p_road = p_grade = p_ext = 0.0
    s_mean = 0.0
    for i in range(4):
        w = x[OMEGA_W + i]
        r_w = mp[i, MP_RW]
        v_i = r_w * w
        f_rr, f_wind, f_g = road_load(v_i, cg, sg, wind, vp)
        t_load = r_w * (f_rr + f_wind + f_g) * 0.25
        f_visc = gear * gear * mp[i, MP_F]
        t_ext = road[RD_EXT_TORQUE + i]
        t_brake = road[RD_BRAKE + i] * smooth_sign(w / w_brake)
        dx[OMEGA_W + i] = (gear * torque[i] - f_visc * w - t_load + t_ext - t_brake) \
            / wheel_inertia(vp, mp[i, MP_J])
        p_fric += f_visc * w * w
        p_brake += t_brake * w
        p_road += 0.25 * (f_rr + f_wind) * v_i
        p_grade += 0.25 * f_g * v_i
        p_ext += t_ext * w
        s_mean += 0.25 * v_i
    dx[DISTANCE] = s_mean
    return p_fric, p_brake, p_road, p_grade, 0.0, p_ext


@jit_inline
def vehicle_derivative(x, torque, mp, vp, road, wk, dx):
    """dx/dt of the wheels, the tyres' load transfer and the 3-DOF body in ``vehicle`` mode
    (module docstring), ``torque`` the motors' (N m); ``wk[WK_N:WK_N + 4]`` takes the normal
    loads. Returns the powers (W) of viscous friction, friction brakes, rolling and aero drag,
    grade, tyre slip (longitudinal and lateral) and the external torques."""
    cg, sg, wind = road[RD_COS_GRADE], road[RD_SIN_GRADE], road[RD_WIND]
    gear = vp[VP_GEAR]
    w_brake = vp[VP_BRAKE_W]
    p_fric = p_brake = p_tyre = p_ext = 0.0
    vx, vy, r = x[VX], x[VY], x[YAW_RATE]
    normal_loads(x[AX_FILT], x[AY_FILT], cg, sg, vp, wk[WK_N:WK_N + 4])
    cd, sd = road[RD_COS_STEER], road[RD_SIN_STEER]
    lf = vp[VP_LF]
    lr = vp[VP_L] - lf
    half_d = 0.5 * vp[VP_TRACK]
    v_floor = vp[VP_V_FLOOR]
    fbx_sum = 0.0
    fby_sum = 0.0
    mz = 0.0
    for i in range(4):
        front = i < 2
        xi = lf if front else -lr
        yi = -half_d if i % 2 == 0 else half_d
        vxi = vx - r * yi
        vyi = vy + r * xi
        if front:
            u = vxi * cd + vyi * sd
            wl = -vxi * sd + vyi * cd
            c_alpha = vp[VP_CF]
        else:
            u = vxi
            wl = vyi
            c_alpha = vp[VP_CR]
        w = x[OMEGA_W + i]
        r_w = mp[i, MP_RW]
        s = r_w * w
        n_i = wk[WK_N + i]
        tb = RD_TYRE + 4 * i
        lam = longitudinal_slip(s, u, v_floor)
        fx = n_i * magic_formula(lam, road[tb], road[tb + 1], road[tb + 2], road[tb + 3])
        alpha = math.atan(wl / max(abs(u), v_floor))
        dn = road[tb + 2] * n_i
        fy = -dn * smooth_sign(c_alpha * alpha / dn) if dn > 0.0 else 0.0
        if front:
            fbx = fx * cd - fy * sd
            fby = fx * sd + fy * cd
        else:
            fbx = fx
            fby = fy
        fbx_sum += fbx
        fby_sum += fby
        mz += xi * fby - yi * fbx
        f_visc = gear * gear * mp[i, MP_F]
        t_ext = road[RD_EXT_TORQUE + i]
        t_brake = road[RD_BRAKE + i] * smooth_sign(w / w_brake)
        dx[OMEGA_W + i] = (gear * torque[i] - f_visc * w - r_w * fx + t_ext - t_brake) \
            / wheel_inertia(vp, mp[i, MP_J])
        p_fric += f_visc * w * w
        p_brake += t_brake * w
        p_tyre += fx * (s - u) - fy * wl
        p_ext += t_ext * w
    f_rr, f_wind, f_g = road_load(vx, cg, sg, wind, vp)
    mass = vp[VP_MASS]
    ax = (fbx_sum - f_rr - f_wind - f_g) / mass
    ay = fby_sum / mass
    dx[VX] = ax + vy * r
    dx[VY] = ay - vx * r
    dx[YAW_RATE] = mz / vp[VP_IZ]
    psi = x[HEADING]
    dx[POS_X] = vx * math.cos(psi) - vy * math.sin(psi)
    dx[POS_Y] = vx * math.sin(psi) + vy * math.cos(psi)
    dx[HEADING] = r
    dx[DISTANCE] = vx
    tau = vp[VP_TAU_LT]
    dx[AX_FILT] = (ax - x[AX_FILT]) / tau
    dx[AY_FILT] = (ay - x[AY_FILT]) / tau
    return p_fric, p_brake, (f_rr + f_wind) * vx, f_g * vx, p_tyre, p_ext
