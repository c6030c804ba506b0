"""The encoders of every topic in the contract (ev_common.topics), in one place: the nodes
publish with them and the composed runner packs its tick frames from their layouts, so both
produce the same bytes for the same values."""
from __future__ import annotations

from typing import Sequence

from ev_common.cdr import Float64MultiArrayEncoder, JointStateEncoder, JointTrajectoryEncoder
from ev_common.topics import (
    DRIVER_CHANNELS,
    MEASUREMENT_CHANNELS,
    PLANT_STATE_CHANNELS,
    SWITCHING_CHANNELS,
    WHEEL_NAMES,
    law_state_channels,
)


def driver_encoder() -> JointStateEncoder:
    """/driver/command: position = DRIVER_CHANNELS values."""
    return JointStateEncoder(DRIVER_CHANNELS, n_position=len(DRIVER_CHANNELS))


def reference_encoder() -> JointTrajectoryEncoder:
    """/differential/wheel_speed_reference: one point, velocities (the wheel speed references
    at the period's start) and accelerations (their rates), fl fr rl rr."""
    return JointTrajectoryEncoder(WHEEL_NAMES)


def command_encoder(law_name: str, param_names: Sequence[str]) -> JointStateEncoder:
    """/inverter/<side>/command: frame_id = law name, position = the law's parameters."""
    return JointStateEncoder(param_names, law_name, n_position=len(param_names))


def law_state_encoder(law_name: str, state_names: Sequence[str]) -> JointStateEncoder:
    """/inverter/<side>/law_state: frame_id = law name, position = the law's state."""
    return JointStateEncoder(state_names, law_name, n_position=len(state_names))


def wheels_encoder() -> JointStateEncoder:
    """/plant/wheels: velocity = wheel speeds, effort = motor torques, fl fr rl rr."""
    return JointStateEncoder(WHEEL_NAMES, n_velocity=len(WHEEL_NAMES),
                             n_effort=len(WHEEL_NAMES))


def plant_state_names(left_law_state: Sequence[str], right_law_state: Sequence[str]
                      ) -> tuple[str, ...]:
    """The columns of /plant/state: t_s, the PLANT_STATE_CHANNELS, then the left and the right
    law's state (``<side>_<state name>``, ev_common.topics.law_state_channels)."""
    return ('t_s', *PLANT_STATE_CHANNELS, *law_state_channels('left', tuple(left_law_state)),
            *law_state_channels('right', tuple(right_law_state)))


def plant_state_encoder(left_law_state: Sequence[str], right_law_state: Sequence[str]
                        ) -> Float64MultiArrayEncoder:
    """/plant/state: rows = the ticks of a vehicle period (one, at t_0), columns =
    :func:`plant_state_names`."""
    names = plant_state_names(left_law_state, right_law_state)
    return Float64MultiArrayEncoder('tick', ','.join(names), len(names))


def samples_encoder(field_names: Sequence[str]) -> Float64MultiArrayEncoder:
    """/plant/samples: rows = switching periods of the vehicle period, columns = the sample
    fields."""
    return Float64MultiArrayEncoder('period', ','.join(field_names), len(field_names))


def measurement_encoder() -> JointStateEncoder:
    """/inverter/<side>/measurement: position = the law's meas vector (MS_* layout)."""
    return JointStateEncoder(MEASUREMENT_CHANNELS, n_position=len(MEASUREMENT_CHANNELS))


def switching_encoder() -> JointStateEncoder:
    """/inverter/<side>/switching: position = (S_a, S_b, S_c)."""
    return JointStateEncoder(SWITCHING_CHANNELS, n_position=len(SWITCHING_CHANNELS))
