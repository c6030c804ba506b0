"""The compiled form of a speed controller: how the composed runner runs a speed loop inside
its compiled tick (ev_rig.compose.tick), as the plant kernel runs a switching law.

A speed controller object (what a :class:`~ev_common.plugins.SpeedControllerPlugin` makes) has
``step(omega_ref_rad_per_s, omega_rad_per_s) -> torque reference (N m)`` in Python, which the
inverter controller node calls. It may also offer ``compiled() -> CompiledSpeedLoop | None``:
the same controller as a compiled (:data:`ev_common.jit.jit`) function

    fn(state: float64[:], params: float64[:], table: float64[:], omega_ref, omega) -> float

with its own state, constant parameters and table (a fuzzy surface, a network's weights). It
must give exactly the torque references of ``step`` from the same state (the rig's PI, FL and
ANN keep one state for both: their ``step`` calls the compiled function), and return NaN when
the speed error is not finite (the runner then lets ``step`` name it). A controller without
``compiled()`` (or returning None) has its ``step`` called in Python before each compiled tick,
which then takes that side's command as given.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ev_common.jit import jit_inline


@dataclasses.dataclass(frozen=True)
class CompiledSpeedLoop:
    """A speed loop as its compiled function and the arrays it works on (module docstring)."""

    fn: Callable
    state: np.ndarray
    params: np.ndarray
    table: np.ndarray


def _reference_at(reference, rate, elapsed_ns):
    return reference + rate * (elapsed_ns * 1e-9)


#: The speed reference of a tick ``elapsed_ns`` (integer ns) after the start of its vehicle
#: period, from the period's reference and rate (/differential/wheel_speed_reference):
#:
#:     omega*(t_k) = omega*(t_j) + a (t_k - t_j)
#:
#: so that a ramp of the drive cycle is followed within the period and a step stays a step
#: (its period has rate 0, ev_driver.profiles.speed_rate_m_per_s2). The inverter controller
#: node, the composed runner and its compiled tick call this one function; on arrays (the
#: analysis) its ``py_func`` gives the same floats.
reference_at = jit_inline(_reference_at)


@jit_inline
def py_min(a, b):
    """Python's ``min(a, b)`` on floats, exactly (the first unless the second is smaller),
    so that a compiled loop clips as its Python twin does, signed zeros included."""
    return b if b < a else a


@jit_inline
def py_max(a, b):
    """Python's ``max(a, b)`` on floats, exactly (the first unless the second is larger)."""
    return b if b > a else a
