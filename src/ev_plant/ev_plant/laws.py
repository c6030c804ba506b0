"""Open-loop switching laws for the plant kernel (the DTC laws live in ev_controllers).

Each law has the kernel's law signature ``law(state, params, table, meas, out)`` (see
:mod:`ev_plant.kernel`) and a constructor that returns a :class:`~ev_plant.plant.SwitchingLaw`
with its parameter and state arrays, so the layout of ``params`` is documented in one place.
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit
from ev_common.switching import SwitchingLaw
from ev_plant.inverter import VECTOR_SWITCHES, vector_voltage
from ev_plant.layout import MS_T, MS_VDC

_TWO_PI = 2.0 * math.pi

#: Rated phase peak voltage over rated frequency of the rig's machine (400 V line-to-line rms,
#: 50 Hz: 230.9 V phase rms, 326.6 V peak): the V/f ratio of the open-loop starts.
RATED_VOLTS_PER_HZ = 400.0 * math.sqrt(2.0 / 3.0) / 50.0
#: Low-frequency voltage boost (V) of the open-loop starts: covers the stator resistance drop.
BOOST_V = 10.0


@jit
def _write_vector(index, out):
    out[0] = VECTOR_SWITCHES[index, 0]
    out[1] = VECTOR_SWITCHES[index, 1]
    out[2] = VECTOR_SWITCHES[index, 2]


@jit
def vector_sequence_law(state, params, table, meas, out):
    """Apply vectors params[1 : 1 + n] cyclically, one per period; n = params[0]."""
    n = int(params[0])
    k = int(state[0])
    _write_vector(int(params[1 + k % n]), out)
    state[0] = (k + 1) % n


def vector_sequence(vectors) -> SwitchingLaw:
    """A fixed sequence of vector numbers 0..7, repeated (``[0]``: inverter off, zero vector)."""
    vectors = [int(v) for v in vectors]
    if not vectors or any(v < 0 or v > 7 for v in vectors):
        raise ValueError(f'vector_sequence: vector numbers must be 0..7, got {vectors}')
    return SwitchingLaw(vector_sequence_law, np.array([len(vectors), *vectors], dtype=float),
                        np.zeros(1))


@jit
def six_step_law(state, params, table, meas, out):
    """Six-step (square-wave) operation at params[0] Hz, phase params[1] rad.

    The vector whose direction is nearest the rotating angle 2 pi f t + phase is applied, so each
    active vector is held for a sixth of the period; the phase-voltage fundamental is
    (2 / pi) V_dc peak.
    """
    theta = (_TWO_PI * params[0] * meas[MS_T] + params[1]) % _TWO_PI
    sector = int((theta + math.pi / 6.0) // (math.pi / 3.0)) % 6
    _write_vector(1 + sector, out)


def six_step(f_hz: float, phase_rad: float = 0.0) -> SwitchingLaw:
    return SwitchingLaw(six_step_law, np.array([f_hz, phase_rad]), np.zeros(1))


@jit
def vf_sigma_delta_law(state, params, table, meas, out):
    """Open-loop V/f with a space-vector sigma-delta modulator, one vector per period.

    params: f_start_hz, f_end_hz, t_ramp_start_s, ramp_s, volts_per_hz, boost_v, ts_s,
    v_dc_model_v. The reference v* = (boost + k_vf |f|) (cos theta, sin theta),
    d theta/dt = 2 pi f(t), f ramping linearly from f_start to f_end over
    [t_ramp_start, t_ramp_start + ramp],
    is limited to the hexagon's inscribed circle V_dc / sqrt(3). Each period the modulator picks,
    among V0..V6, the vector that keeps the integrated error e = integral (v* - v) dt (state[1:3],
    V s) smallest, so the applied volt-seconds track the reference to within one vector-period.
    state[0] is theta (rad). The modulator computes with the measured bus voltage, or with
    ``v_dc_model_v`` when that is > 0: then its vector sequence does not depend on the plant's
    state at all, which is what a convergence study of the plant needs.
    """
    t = meas[MS_T]
    f0, f1, t0, ramp = params[0], params[1], params[2], params[3]
    k_vf, boost, ts = params[4], params[5], params[6]
    frac = min(max((t - t0) / ramp, 0.0), 1.0)
    f = f0 + (f1 - f0) * frac
    v_dc = params[7] if params[7] > 0.0 else meas[MS_VDC]
    amp = min(boost + k_vf * abs(f), v_dc / math.sqrt(3.0))
    theta = state[0]
    va_ref = amp * math.cos(theta)
    vb_ref = amp * math.sin(theta)
    best = 0
    best_err = 1e300
    for idx in range(7):
        va, vb = vector_voltage(idx, v_dc)
        ea = state[1] + (va_ref - va) * ts
        eb = state[2] + (vb_ref - vb) * ts
        err = ea * ea + eb * eb
        if err < best_err:
            best_err = err
            best = idx
    va, vb = vector_voltage(best, v_dc)
    state[1] += (va_ref - va) * ts
    state[2] += (vb_ref - vb) * ts
    state[0] = (theta + _TWO_PI * f * ts) % _TWO_PI
    _write_vector(best, out)


def vf_sigma_delta(f_start_hz: float, f_end_hz: float, ramp_s: float, volts_per_hz: float,
                   boost_v: float, ts_s: float, v_dc_model_v: float = 0.0,
                   t_ramp_start_s: float = 0.0) -> SwitchingLaw:
    """Open-loop V/f ramp (see :func:`vf_sigma_delta_law`); v_dc_model_v = 0: measured bus."""
    if ramp_s <= 0.0 or ts_s <= 0.0:
        raise ValueError('vf_sigma_delta: ramp_s and ts_s must be > 0')
    return SwitchingLaw(vf_sigma_delta_law,
                        np.array([f_start_hz, f_end_hz, t_ramp_start_s, ramp_s, volts_per_hz,
                                  boost_v, ts_s, v_dc_model_v]),
                        np.zeros(3))


@jit
def sine_triangle_pwm_law(state, params, table, meas, out):
    """Open-loop sine-triangle PWM, sampled at each period's start: leg k is on while its
    reference m cos(2 pi f t - 2 pi k / 3) exceeds a triangular carrier of frequency f_c
    between -1 and 1 (a pole duty of (1 + m cos(...)) / 2 over a carrier period, resolved to
    the plant's period Ts). params: m, f_hz, f_carrier_hz."""
    t = meas[MS_T]
    m, f, fc = params[0], params[1], params[2]
    phase = (t * fc) % 1.0
    carrier = 4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase
    for k in range(3):
        ref = m * math.cos(_TWO_PI * f * t - _TWO_PI * k / 3.0)
        out[k] = 1 if ref > carrier else 0


def sine_triangle_pwm(modulation: float, f_hz: float, f_carrier_hz: float) -> SwitchingLaw:
    """Sine-triangle PWM (:func:`sine_triangle_pwm_law`): a two-level inverter's textbook
    modulation, the operating point of the average-loss closed forms."""
    if not 0.0 <= modulation <= 1.0 or f_hz < 0.0 or f_carrier_hz <= 0.0:
        raise ValueError('sine_triangle_pwm: 0 <= modulation <= 1, f_hz >= 0, f_carrier_hz > 0')
    return SwitchingLaw(sine_triangle_pwm_law, np.array([modulation, f_hz, f_carrier_hz]),
                        np.zeros(1))


@jit
def fixed_switches_law(state, params, table, meas, out):
    """Apply the switching state params[0:3] (S_a, S_b, S_c): what the plant applies in
    switching exchange mode, where the controller chose it from the measurement it was sent."""
    out[0] = int(params[0])
    out[1] = int(params[1])
    out[2] = int(params[2])


def fixed_switches() -> SwitchingLaw:
    """A law whose output is set from outside each period (``law.params[:3] = s_a, s_b, s_c``)."""
    return SwitchingLaw(fixed_switches_law, np.zeros(3), np.zeros(1))
