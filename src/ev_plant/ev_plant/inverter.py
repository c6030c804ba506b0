"""Two-level voltage-source inverter feeding two motors in parallel (one side of the car).

Switching state (S_a, S_b, S_c), S = 1: upper switch on. With an isolated star point the phase
voltages are v_aN = V_dc (2 S_a - S_b - S_c) / 3 (and cyclic), so in amplitude-invariant
alpha-beta:  v_alpha = V_dc (2 S_a - S_b - S_c) / 3,  v_beta = V_dc (S_b - S_c) / sqrt(3).
Both motors of a side see the same voltage vector. DC current:
i_dc = sum over the two motors of (S_a i_a + S_b i_b + S_c i_c); with i_a + i_b + i_c = 0 this
makes V_dc i_dc equal the motors' input power 1.5 (v . i) exactly (ideal, lossless switches).

Vector numbering (Takahashi): V0 = 000, V1 = 100, V2 = 110, V3 = 010, V4 = 011, V5 = 001,
V6 = 101, V7 = 111; V1..V6 point at 0, 60, ..., 300 degrees.
"""
from __future__ import annotations

from ev_common.jit import jit
from ev_common.switching import (  # noqa: F401  (re-exported: the plant's inverter model)
    SQRT3,
    VECTOR_SWITCHES,
    alpha_beta_voltage,
    vector_index,
    vector_voltage,
)


@jit
def phase_currents(i_alpha, i_beta):
    """(i_a, i_b, i_c) from alpha-beta currents (inverse Clarke, amplitude invariant)."""
    return (i_alpha, -0.5 * i_alpha + 0.5 * SQRT3 * i_beta, -0.5 * i_alpha - 0.5 * SQRT3 * i_beta)


@jit
def dc_current(sa, sb, sc, i_alpha_1, i_beta_1, i_alpha_2, i_beta_2):
    """DC-side current (A) of an inverter feeding two motors."""
    a1, b1, c1 = phase_currents(i_alpha_1, i_beta_1)
    a2, b2, c2 = phase_currents(i_alpha_2, i_beta_2)
    return sa * (a1 + a2) + sb * (b1 + b2) + sc * (c1 + c2)
