"""The switching-law contract between an inverter controller and the plant kernel.

Two-level inverter, switching state (S_a, S_b, S_c), S = 1: upper switch on. With an isolated
star point the phase voltages are v_aN = V_dc (2 S_a - S_b - S_c) / 3 (and cyclic), so in
amplitude-invariant alpha-beta:  v_alpha = V_dc (2 S_a - S_b - S_c) / 3,
v_beta = V_dc (S_b - S_c) / sqrt(3).

Vector numbering (Takahashi): V0 = 000, V1 = 100, V2 = 110, V3 = 010, V4 = 011, V5 = 001,
V6 = 101, V7 = 111; V1..V6 point at 0, 60, ..., 300 degrees.

A switching law is a compiled (:data:`ev_common.jit.jit`) function

    law(state: float64[:], params: float64[:], table: float64[:], meas: float64[:],
        out: int64[3]) -> None

evaluated at the start of every switching period Ts. It reads what the inverter's controller can
measure (``meas``, layout ``MS_*`` below), may update its own ``state`` and writes (S_a, S_b, S_c)
into ``out``; the vector is held for the period. The same function runs in the plant kernel (tick
exchange mode: the controller sends ``params`` once per control tick) and in the controller
process (switching exchange mode), with identical results.

``table`` is the law's constant data (compiled fuzzy surfaces, neural-network weights). It is
never sent: both hosts build it from the same shipped file. A law with a non-empty table carries
the table's CRC-32 (:func:`table_crc32`) as its *last* parameter, so that the host of a law
can check that it runs the table the controller configured (:meth:`SwitchingLaw.check_table`).
"""
from __future__ import annotations

import dataclasses
import zlib
from typing import Callable

import numpy as np

from ev_common.jit import jit, jit_inline

#: (S_a, S_b, S_c) of vectors V0..V7.
VECTOR_SWITCHES = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                            [0, 1, 1], [0, 0, 1], [1, 0, 1], [1, 1, 1]], dtype=np.int64)
SQRT3 = np.sqrt(3.0)

# --- measurement vector of one inverter (what its controller can measure) -------------------
MS_T = 0                # time at the start of the switching period (s)
#: DC-bus voltage (V) at the start of the period, with the previous period's vectors applied.
MS_VDC = 1
#: Motor k (0: front, 1: rear of this side) at MS_MOTOR + 4 k: i_a, i_b, i_c (A), omega_m (rad/s)
MS_MOTOR = 2
#: DC-bus voltage averaged over the period that just ended (V): what an integrating (or
#: anti-alias filtered) bus-voltage measurement gives. The plant has no DC-link capacitor, so
#: the bus steps by R_b di_dc with every vector and a point sample misses the volt-seconds.
MS_VDC_MEAN = 10
#: Winding temperature of motor k (degC) at MS_TW + k: the winding sensor (a KTY or PT1000 in
#: the end winding, as traction motors have), read at the period's start.
MS_TW = 11
#: The inverter's hottest device junction (degC): a drive's module sensor or junction
#: estimate; the plant's junctions follow the losses only with their thermal coupling
#: (ev_plant.power_thermal), else they sit at the fixed temperature of the losses' curves.
MS_TJ = 13
#: The inverter's protection state: 0, or the code of the protection that tripped it and
#: opened its switches (ev_plant.layout.TRIP_NAMES: 1 overcurrent, 2 DC-link overvoltage, 3
#: junction over-temperature); from then on the plant ignores the law's switch states.
MS_TRIP = 14
N_MEAS = 15


class LawError(ValueError):
    """A switching law's parameters or state are not valid."""


@jit
def vector_index(sa, sb, sc):
    """Vector number 0..7 of a switching state (inverse of VECTOR_SWITCHES)."""
    code = sa * 4 + sb * 2 + sc
    # codes 0..7 of (Sa Sb Sc) as binary -> Takahashi vector number
    return (0, 5, 3, 4, 1, 6, 2, 7)[code]


@jit
def alpha_beta_voltage(sa, sb, sc, v_dc):
    """(v_alpha, v_beta) in V of a switching state at DC voltage v_dc."""
    return v_dc * (2.0 * sa - sb - sc) / 3.0, v_dc * (sb - sc) / SQRT3


@jit
def vector_voltage(index, v_dc):
    """(v_alpha, v_beta) in V of vector number ``index`` (0..7) at DC voltage v_dc."""
    return alpha_beta_voltage(VECTOR_SWITCHES[index, 0], VECTOR_SWITCHES[index, 1],
                              VECTOR_SWITCHES[index, 2], v_dc)


@jit
def clarke(i_a, i_b, i_c):
    """(i_alpha, i_beta) of three phase currents (amplitude-invariant Clarke transform)."""
    return (2.0 * i_a - i_b - i_c) / 3.0, (i_b - i_c) / SQRT3


@dataclasses.dataclass
class SwitchingLaw:
    """A compiled switching law with its parameter and state arrays.

    ``state`` is updated in place by every call, so a law instance belongs to one run.
    """

    fn: Callable
    params: np.ndarray
    state: np.ndarray
    table: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        self.params = np.ascontiguousarray(self.params, dtype=np.float64)
        self.state = np.ascontiguousarray(self.state, dtype=np.float64)
        self.table = np.ascontiguousarray(self.table, dtype=np.float64)
        self.table.flags.writeable = False
        # once: a host checks every tick's command against it (a 6.5k-value surface costs
        # ~20 us to hash, a third of a tick)
        self._table_crc = table_crc32(self.table) if self.table.size else 0.0
        if not np.all(np.isfinite(self.params)):
            raise LawError(f'switching law {self.name}: parameters contain NaN or inf: '
                           f'{self.params}')

    @property
    def name(self) -> str:
        return getattr(self.fn, '__name__', repr(self.fn))

    def check_table(self, params) -> None:
        """Raise :class:`LawError` unless ``params`` (a command for this law) names this law's
        table by its CRC-32 in its last slot (laws without a table: nothing to check)."""
        if self.table.size == 0:
            return
        mine = self._table_crc
        if params[-1] != mine:
            raise LawError(f'switching law {self.name}: the command names table CRC-32 '
                           f'{params[-1]!r}, this host has {mine} (the controller and the '
                           f'plant loaded different surface or weights files)')

    def copy(self) -> 'SwitchingLaw':
        return SwitchingLaw(self.fn, self.params.copy(), self.state.copy(), self.table)


def table_crc32(table: np.ndarray) -> float:
    """CRC-32 of a law table's float64 bytes, as a float (exact: it is < 2**32)."""
    return float(zlib.crc32(np.ascontiguousarray(table, dtype=np.float64).tobytes()))


@jit_inline
def blanking_error(s_new, i, b):
    """The effective-state error e = b (d - s) of a leg that commutates into state ``s_new``
    with current ``i`` (A, > 0 out of the leg) at the start of a period of which its dead time
    is the fraction ``b`` = t_d / T_s. While both gates are off the current takes a diode:
    the lower one (pole at the negative rail, d = 0) for i > 0, the upper one (pole at V_dc,
    d = 1) for i < 0, so a rise against a positive current (e = -b) or a fall against a
    negative one (e = +b) shifts the period's mean pole voltage by e V_dc, the classic
    dead-time error t_d V_dc per commutation; one that the current follows at once costs
    nothing (e = 0), nor does one without current. The current's sign is the one at the
    commutation: the blanking lasts t_d << T_s at the period's start. The plant's inverter
    (ev_plant.inverter.blanked_leg) and the DTC family's estimator compensation
    (ev_controllers.dtc.dead_time_feedforward) share it."""
    if i == 0.0:
        return 0.0
    d = 0 if i > 0.0 else 1
    return b * (d - s_new)
