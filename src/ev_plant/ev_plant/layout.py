"""Array layouts shared by the compiled kernel and its Python wrappers.

The kernel works on flat float64 arrays; these integer constants name their slots, in one place.
Wheel and motor order everywhere: fl, fr, rl, rr (paper section 2.1: i = 1..4). The left inverter
feeds fl and rl, the right inverter fr and rr.
"""
from __future__ import annotations

from ev_common.switching import (  # noqa: F401  (re-exported)
    MS_MOTOR,
    MS_T,
    MS_TJ,
    MS_TRIP,
    MS_TW,
    MS_VDC,
    MS_VDC_MEAN,
    N_MEAS,
)

WHEEL_NAMES = ('fl', 'fr', 'rl', 'rr')
N_MOTORS = 4
N_INVERTERS = 2
INVERTER_NAMES = ('left', 'right')
#: Motors of each inverter, (left, right): the two motors of one side share its phase voltages.
INVERTER_MOTORS = ((0, 2), (1, 3))

# --- plant state vector x -----------------------------------------------------------------
#: Motor m occupies PSI + 4 m .. PSI + 4 m + 3: psi_s_alpha, psi_s_beta, psi_r_alpha, psi_r_beta
#: (stator and rotor flux linkage, stationary frame, amplitude-invariant Clarke, Wb).
PSI = 0
OMEGA_W = 16            # 4 wheel angular speeds (rad/s); motor speed = gear_ratio * wheel speed
VX = 20                 # body longitudinal speed (m/s), vehicle mode
VY = 21                 # body lateral speed (m/s, +right), vehicle mode
YAW_RATE = 22           # yaw rate (rad/s, +clockwise seen from above = turning right)
POS_X = 23              # position in the ground frame (m)
POS_Y = 24
HEADING = 25            # heading (rad)
DISTANCE = 26           # distance travelled (m): integral of |v| (motor_only: mean wheel R w)
AX_FILT = 27            # filtered longitudinal and lateral acceleration for load transfer (m/s2)
AY_FILT = 28
SOC = 29                # battery state of charge (1)
E_CHEM = 30             # integral of OCV * i_bat: energy from the cells' chemistry (J)
E_BATT_LOSS = 31        # integral of R_b i_bat^2 (J)
E_CU = 32               # 4 motor copper-loss integrals, 1.5 (R_s |i_s|^2 + R_r |i_r|^2) (J)
E_FRICTION = 36         # motor viscous friction loss (J)
E_ROAD = 37             # work against rolling resistance and aero drag (J)
E_GRADE = 38            # work against gravity on the grade (potential energy gained) (J)
E_TYRE = 39             # tyre slip loss, longitudinal and lateral (J), vehicle mode
#: Terminal energy drawn and returned (J), metered as a battery management system meters them:
#: per control tick, the tick's net terminal energy (E_TERM_NET's change) counts as drawn if
#: positive, returned if negative; set at the end of every tick, not integrated.
E_TERM_OUT = 40
E_TERM_IN = 41
Q_DC = 42               # 2 charge integrals of the inverters' DC currents (C)
E_EXT = 44              # work of the external wheel torques (J), an input like the battery's
#: Mean DC-bus voltage over the last switching period (V); set per period, not integrated.
V_DC_MEAN = 45
E_BRAKE = 46            # friction-brake loss (J)
V_C = 47                # DC-link capacitor voltage = the bus voltage (V)
Q_VC = 48               # integral of V_C (V s): the period mean of the bus voltage
E_TERM_NET = 49         # integral of v_dc i_bat: net terminal energy (J)
E_TERM_MARK = 50        # E_TERM_NET at the end of the last metered tick (J)
#: 6 counts of leg commutations (switch-state changes between periods): left a b c, right a b c
N_COMM = 51
E_INV_COND = 57         # inverter conduction loss, both inverters (J)
E_INV_SW = 58           # inverter switching loss, both inverters (J)
#: Switching-loss power (W) of each inverter over the present period: the period's commutation
#: energy / ts, drawn from the DC link while the period lasts; set per period, not integrated.
P_SW = 59
#: Iron-loss power (W) of the four motors over the present control tick (ev_plant.kernel.
#: tick_iron_loss at the tick's start), drawn from the DC link; set per tick, not integrated.
P_FE = 61
E_FE = 62               # iron loss, four motors (J)
#: 4 angles (rad) of each motor's stator flux at the start of the present tick: the stator
#: frequency of the iron loss is their change over a tick; set per tick, not integrated.
TH_FE = 63
#: 4 rotor copper-loss integrals, 1.5 R_r |i_r|^2 (J): the rotor's share of E_CU
E_CU_R = 67
#: The slots below N_INTEGRATED are RK4's; those from it on are set per tick, not integrated.
N_INTEGRATED = 71
#: The inverters' devices (ev_plant.power_thermal), 24: device 12 inv + 4 leg + d of inverter
#: inv (0 left, 1 right), leg (a b c), d = 0 upper IGBT, 1 lower IGBT, 2 upper diode, 3 lower
#: diode.
N_DEVICES = 24
FOSTER_STAGES = 4
#: The slots from N_INTEGRATED to N_STAGE are not integrated but read by the derivative, so
#: RK4's stage state holds them too (ev_plant.kernel.sync_stage_state): TH_SEG, TH_WT, the
#: segment of the part's curve temperatures each device's T_j lies in and its weight in it
#: (the drops' interpolation); GATES_OFF, 1 for an inverter whose protection tripped (all six
#: switches open: its legs follow their currents through the diodes, ev_plant.inverter.
#: open_inverter).
TH_SEG = N_INTEGRATED
TH_WT = TH_SEG + N_DEVICES
GATES_OFF = TH_WT + N_DEVICES
N_STAGE = GATES_OFF + 2
#: 4 temperatures (degC) of each thermal node (ev_plant.motor_thermal): winding, rotor, frame
TH_W = N_STAGE
TH_R = TH_W + 4
TH_F = TH_R + 4
#: E_CU and E_CU_R of each motor at the last thermal update (J)
E_CU_MARK = TH_F + 4
E_CU_R_MARK = E_CU_MARK + 4
#: 4 iron-loss powers (W) of each motor over the present control tick (their sum is P_FE)
P_FE_M = E_CU_R_MARK + 4
#: E_DEV: each device's loss energy (J, its conduction sampled at each period's start and its
#: commutations' switching energies), set per period; E_DEV_MARK: E_DEV at the last thermal
#: update; TH_FOSTER: the Foster stages' temperature rises above the case (K, 4 per device);
#: TH_J: junction temperatures (degC); TH_HS: the two heatsinks (degC); TH_LEG_IGBT,
#: TH_LEG_DIODE: each leg's hotter IGBT and diode (degC, 6 each: left a b c, right a b c).
E_DEV = P_FE_M + 4
E_DEV_MARK = E_DEV + N_DEVICES
TH_FOSTER = E_DEV_MARK + N_DEVICES
TH_J = TH_FOSTER + FOSTER_STAGES * N_DEVICES
TH_HS = TH_J + N_DEVICES
TH_LEG_IGBT = TH_HS + 2
TH_LEG_DIODE = TH_LEG_IGBT + 6
#: Each inverter's trip (ev_plant.protection), latched: its protection (TRIP_* codes; 0 none),
#: the time it tripped (s), the value that tripped it (A, V or degC) and the leg (0 a, 1 b,
#: 2 c; -1 for the DC link).
TRIP_CAUSE = TH_LEG_DIODE + 6
TRIP_T = TRIP_CAUSE + 2
TRIP_VALUE = TRIP_T + 2
TRIP_LEG = TRIP_VALUE + 2
N_STATE = TRIP_LEG + 2
#: Protection codes of TRIP_CAUSE (and of the measurement's MS_TRIP).
TRIP_OVERCURRENT, TRIP_OVERVOLTAGE, TRIP_OVERTEMPERATURE = 1, 2, 3
TRIP_NAMES = ('', 'overcurrent', 'dc_overvoltage', 'junction_overtemperature')

# --- per-wheel parameter row (motor_p[m, :]): the wheel's motor and its tyre's radius -------
#: (MP_KH, MP_KE: the iron-loss coefficients k_h, k_e of MotorParams)
MP_RS, MP_RR, MP_LS, MP_LR, MP_LM, MP_P, MP_J, MP_F, MP_DET, MP_RW, MP_KH, MP_KE = range(12)
#: The thermal network's (ev_plant.motor_thermal): the resistances at the reference
#: temperature (ohm), their coefficients (1/K), the reference and the ambient (degC), 1 when
#: the resistances follow the temperatures, then the per-tick transition Phi (3 x 3, row-major)
#: and input matrix Gamma (3 x 4: P_cu,s, P_cu,r, P_fe, T_a) of the nodes (w, r, f).
(MP_RS_REF, MP_RR_REF, MP_ALPHA_S, MP_ALPHA_R, MP_T_REF, MP_T_AMB,
 MP_FEEDBACK) = range(12, 19)
MP_PHI = 19
MP_GAMMA = 28
#: The magnetising curve (MotorParams.magnetising_*): its number of breakpoints (0: linear
#: L_m), then the currents (A) and the fluxes (Wb) of up to MAGNETISING_POINTS breakpoints.
MP_SAT_N = 40
MP_SAT_I = 41
MP_SAT_PSI = 53
N_MP = 65

# --- vehicle parameter vector (veh_p) ------------------------------------------------------
#: (the wheel radius is per wheel: MP_RW); VP_INV_* the inverter losses (InverterLossParams),
#: VP_INV_ON 1 when any is non-zero, VP_INV_TD the dead time (s)
(VP_MASS, VP_IZ, VP_JW, VP_GEAR, VP_AREA, VP_CD, VP_CRR, VP_RHO, VP_L, VP_TRACK, VP_LF,
 VP_HCG, VP_CF, VP_CR, VP_TAU_LT, VP_V_ROLL, VP_V_FLOOR, VP_RB, VP_CAP_AS,
 VP_BRAKE_W, VP_C_DC, VP_INV_VCE0, VP_INV_RCE, VP_INV_VF0, VP_INV_RF, VP_INV_EON, VP_INV_EOFF,
 VP_INV_EREC, VP_INV_IREF, VP_INV_VREF, VP_INV_ON, VP_INV_TD) = range(32)
#: A datasheet part's curves (InverterLossParams.part, ev_plant.devices), 1 in VP_INV_CURVES:
#: the IGBT's and the diode's forward drop (V) at each of up to DEV_TEMPS junction
#: temperatures of the data (their number and values in VP_DEV_NT_*, VP_DEV_T_*), and E_on,
#: E_off, E_rr (J, at the test voltage VP_DEV_VTEST), on a square-law current grid of N_GRID
#: points, i_k = I_top (k / (N_GRID - 1))^2 up to VP_DEV_ITOP (A): dense at the knee of the
#: drops near 0 A, coarse where the curves are straight.
VP_INV_CURVES = 32
VP_DEV_ITOP = 33
VP_DEV_VTEST = 34
N_GRID = 256
DEV_TEMPS = 4
VP_DEV_NT_IGBT = 35
VP_DEV_NT_DIODE = 36
VP_DEV_T_IGBT = 37
VP_DEV_T_DIODE = VP_DEV_T_IGBT + DEV_TEMPS
VP_DEV_IGBT = VP_DEV_T_DIODE + DEV_TEMPS
VP_DEV_DIODE = VP_DEV_IGBT + DEV_TEMPS * N_GRID
VP_DEV_EON = VP_DEV_DIODE + DEV_TEMPS * N_GRID
VP_DEV_EOFF = VP_DEV_EON + N_GRID
VP_DEV_ERR = VP_DEV_EOFF + N_GRID
#: The grid itself, for the kernel's lookup: 1 / I_top (1/A), each point i_k (A) and the
#: inverse of each interval's width, 1 / (i_k+1 - i_k) (1/A; the last one 0, unused).
VP_DEV_INV_ITOP = VP_DEV_ERR + N_GRID
VP_DEV_GRID_I = VP_DEV_INV_ITOP + 1
VP_DEV_GRID_INV = VP_DEV_GRID_I + N_GRID
#: The devices' thermal network (InverterThermalParams, ev_plant.power_thermal): 1 when the
#: junction temperatures follow the losses (else fixed at VP_TJ_FIXED); the IGBT's and the
#: diode's Foster stages (r_th K/W, tau s; FOSTER_STAGES each, unused ones r = 0), the case to
#: heatsink resistance per module (K/W), the heatsink's resistance to the coolant (K/W) and
#: its capacitance (J/K), the coolant's temperature (degC).
VP_TJ_COUPLED = VP_DEV_GRID_INV + N_GRID
VP_TJ_FIXED = VP_TJ_COUPLED + 1
VP_FOSTER_R_IGBT = VP_TJ_FIXED + 1
VP_FOSTER_TAU_IGBT = VP_FOSTER_R_IGBT + FOSTER_STAGES
VP_FOSTER_R_DIODE = VP_FOSTER_TAU_IGBT + FOSTER_STAGES
VP_FOSTER_TAU_DIODE = VP_FOSTER_R_DIODE + FOSTER_STAGES
VP_R_CS = VP_FOSTER_TAU_DIODE + FOSTER_STAGES
VP_R_HS = VP_R_CS + 1
VP_C_HS = VP_R_HS + 1
VP_T_COOL = VP_C_HS + 1
#: The protection (ProtectionParams, ev_plant.protection): 1 when any is on; the per-leg
#: overcurrent threshold (A), the DC-link overvoltage (V) and the junction over-temperature
#: (degC), each 0 when off; the substeps per substep while an inverter's gates are off; and
#: the diodes' conduction band per volt of the bus (A/V). (Whether a trip stops the run is the
#: host's: ProtectionParams.on_trip.)
VP_PROT_ON = VP_T_COOL + 1
VP_PROT_OC = VP_PROT_ON + 1
VP_PROT_OV = VP_PROT_OC + 1
VP_PROT_OT = VP_PROT_OV + 1
VP_PROT_SUB = VP_PROT_OT + 1
VP_PROT_BAND = VP_PROT_SUB + 1
N_VP = VP_PROT_BAND + 1

# --- road input (road) -----------------------------------------------------------------------
RD_GRADE = 0            # road grade angle alpha (rad), > 0 uphill
RD_STEER = 1            # front road-wheel steering angle delta (rad), > 0 turns right (paper)
RD_WIND = 2             # wind speed along the direction of travel (m/s), > 0 tail wind
RD_TYRE = 3             # 4 x (B, C, D, E) magic formula per wheel, fl fr rl rr
#: 4 external torques at the wheels (N m, > 0 drives forward): a load machine or disturbance.
RD_EXT_TORQUE = 19
#: cos and sin of grade and steering, computed once per tick by RoadInput.pack, not per substep.
RD_COS_GRADE = 23
RD_SIN_GRADE = 24
RD_COS_STEER = 25
RD_SIN_STEER = 26
#: 4 friction-brake torques (N m at the wheel, >= 0, opposing the wheel's rotation): the
#: inverter controllers' command, set per tick.
RD_BRAKE = 27
N_ROAD = 31

# --- measurement vector of one inverter: the switching-law contract, MS_* (ev_common.switching)

# --- per-switching-period samples (one row per period) ---------------------------------------
SAMPLE_FIELDS = (
    ('t_s', 's'),
    *((f'torque_n_m_{w}', 'N m') for w in WHEEL_NAMES),
    *((f'psi_s_wb_{w}', 'Wb') for w in WHEEL_NAMES),
    *((f'psi_s_alpha_wb_{w}', 'Wb') for w in WHEEL_NAMES),
    *((f'psi_s_beta_wb_{w}', 'Wb') for w in WHEEL_NAMES),
    *((f'i_s_alpha_a_{w}', 'A') for w in WHEEL_NAMES),
    *((f'i_s_beta_a_{w}', 'A') for w in WHEEL_NAMES),
    *((f'omega_m_rad_per_s_{w}', 'rad/s') for w in WHEEL_NAMES),
    *((f'vector_{n}', '1') for n in INVERTER_NAMES),
    *((f'i_dc_a_{n}', 'A') for n in INVERTER_NAMES),
    *((f'i_dc_mean_a_{n}', 'A') for n in INVERTER_NAMES),
    ('v_dc_v', 'V'),
)
"""Columns of the sample array. Everything but ``i_dc_mean_a_*`` is taken at the start of the
period, after the law chose the vector (so ``i_dc_a_*`` and ``v_dc_v`` are the instantaneous
values with that vector applied); ``i_dc_mean_a_*`` is the mean DC current over the period."""
#: The /plant/samples channels' names, in order (SAMPLE_FIELDS without the units).
SAMPLE_NAMES = tuple(n for n, _u in SAMPLE_FIELDS)
SAMPLE_INDEX = {name: i for i, (name, _unit) in enumerate(SAMPLE_FIELDS)}
SM_T = 0
SM_TORQUE = 1
SM_PSI_S = 5
SM_PSI_ALPHA = 9
SM_PSI_BETA = 13
SM_I_ALPHA = 17
SM_I_BETA = 21
SM_OMEGA_M = 25
SM_VECTOR = 29
SM_I_DC = 31
SM_I_DC_MEAN = 33
SM_VDC = 35
N_SAMPLE = 36

assert len(SAMPLE_FIELDS) == N_SAMPLE
assert SAMPLE_INDEX['v_dc_v'] == SM_VDC and SAMPLE_INDEX['vector_left'] == SM_VECTOR

#: The kernel's work array, shared by its parts within one derivative: 16 currents (4 per
#: motor: i_s alpha, beta, i_r alpha, beta), the 4 normal loads (N) of vehicle mode, then the
#: blanking error of each leg in the present period (left a b c, right a b c; the shift of its
#: mean state, ev_common.switching.blanking_error: 0 unless it commutated against its current),
#: then each leg's devices' curves held for the period (left a b c, right a b c; WK_LEG per
#: leg: the upper IGBT's, the lower IGBT's, the upper and the lower diode's drop in V (-1
#: until first read) and its slope in ohm, then the leg's |current| at the period's start in
#: A; ev_plant.inverter.held_drop).
WK_I = 0
WK_N = 16
WK_B = 20
WK_D = 26
WK_LEG = 9
N_WORK = WK_D + 6 * WK_LEG
