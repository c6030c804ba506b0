"""Integration substep: halving h changes the torque trace by less than the documented bound."""
import pytest

from ev_plant.convergence import study
from tests.conftest import replace

# Bound documented in docs/convergence.md and ros2_ws/config/plant.yaml: at the chosen
# h = ts = 50 us the torque trace is within 1e-4 N m of the reference at h = ts / 32, i.e. 2e-4
# of the DTC hysteresis band (0.5 N m). Observed: ~3e-6 N m.
BOUND_N_M = 1e-4


@pytest.mark.parametrize('mechanics', ['motor_only', 'vehicle'])
def test_halving_h_changes_torque_less_than_bound(params, mechanics):
    errs = study(replace(params, sim={'mechanics': mechanics}), 0.2, divisors=(1, 2, 4),
                 reference_divisor=16)
    assert errs[1] < BOUND_N_M
    # RK4 is 4th order: each halving divides the error by ~16; require at least 8
    assert errs[1] / errs[2] > 8 and errs[2] / errs[4] > 8

