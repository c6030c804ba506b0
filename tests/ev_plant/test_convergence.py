"""Integration substep: halving h changes the torque trace by less than the documented bound."""
import pytest

from ev_plant.convergence import study
from tests.conftest import replace

# Bound documented in docs/plant.md and ros2_ws/config/plant.yaml: at the chosen h = ts = 50 us
# the torque trace is within 5e-3 N m of the reference at h = ts / 16, i.e. 1 % of the DTC
# hysteresis band (0.5 N m). Observed: 6e-4 N m (0.2 s), 1.7e-3 (0.3 s); the stiffest mode is
# the DC-link capacitor's 1 / (R_b C) = 4000 /s (h lambda = 0.2).
BOUND_N_M = 5e-3


@pytest.mark.parametrize('mechanics', ['motor_only', 'vehicle'])
def test_halving_h_changes_torque_less_than_bound(params, mechanics):
    errs = study(replace(params, sim={'mechanics': mechanics}), 0.2, divisors=(1, 2, 4),
                 reference_divisor=16)
    assert errs[1] < BOUND_N_M
    # RK4 is 4th order: each halving divides the error by ~16; require at least 8
    assert errs[1] / errs[2] > 8 and errs[2] / errs[4] > 8

