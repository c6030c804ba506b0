"""Shared test setup: DDS stays on this machine and every pytest worker gets its own domain."""
import dataclasses

import pytest

from ev_rig.testing import isolate_dds

isolate_dds()       # before anything imports rclpy (the plug-in's hook comes later)

from ev_plant.params import PlantParams, load_plant_params  # noqa: E402


@pytest.fixture(scope='session')
def params() -> PlantParams:
    """The rig's default plant parameters (ros2_ws/config/plant.yaml)."""
    return load_plant_params()


#: A hand-valued inverter (threshold-and-slope drops, switching energies linear in current at a
#: 200 A / 600 V reference point) of a 1200 V, 200 A module's order, for the tests of that
#: model; inverter_losses.plant.yaml names a datasheet part instead.
HAND_INVERTER = {'igbt_threshold_v': 0.85, 'igbt_slope_ohm': 0.006, 'diode_threshold_v': 0.80,
                 'diode_slope_ohm': 0.004, 'turn_on_energy_j': 0.017,
                 'turn_off_energy_j': 0.022, 'recovery_energy_j': 0.012}


def replace(params: PlantParams, **sections) -> PlantParams:
    """Copy of ``params`` with fields changed per section: replace(p, sim={'mechanics': ...})."""
    changes = {name: dataclasses.replace(getattr(params, name), **fields)
               for name, fields in sections.items()}
    return dataclasses.replace(params, **changes)
