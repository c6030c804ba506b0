"""Electronic differential against its closed form (paper eqs 20-22)."""
import math

import pytest

from ev_controllers.differential import wheel_speed_references
from ev_controllers.params import DifferentialParams

P = DifferentialParams(wheelbase_m=2.5, track_width_m=1.5, wheel_radius_m=0.32)
V = 50.0 / 3.6


def test_straight_both_sides_equal_v_over_r():
    left, right = wheel_speed_references(V, 0.0, P)
    assert left == right == pytest.approx(V / 0.32, rel=1e-15)


@pytest.mark.parametrize('delta_deg', (7.0, -7.0, 2.0))
def test_turn_closed_form(delta_deg):
    """d_omega = d_w tan(delta) / L_w * V / R_w; omega_L = V/R + d_omega/2 and
    omega_R = V/R - d_omega/2; delta > 0 turns right, so the right (inner) side is slower."""
    delta = math.radians(delta_deg)
    left, right = wheel_speed_references(V, delta, P)
    d_omega = 1.5 * math.tan(delta) / 2.5 * V / 0.32
    assert left == pytest.approx(V / 0.32 + d_omega / 2, rel=1e-14)
    assert right == pytest.approx(V / 0.32 - d_omega / 2, rel=1e-14)
    assert (right < left) == (delta_deg > 0)
    # the mean is the straight-line speed: the ED only redistributes
    assert (left + right) / 2 == pytest.approx(V / 0.32, rel=1e-14)


def test_nan_is_rejected():
    with pytest.raises(ValueError, match='non-finite'):
        wheel_speed_references(float('nan'), 0.0, P)


@pytest.mark.parametrize('delta_deg', (0.0, 7.0, -7.0))
def test_the_wheels_reference_rates_are_the_time_derivative(delta_deg):
    """At a held steering angle eqs 20-22 are linear in V, so the map of the speed's rate is the
    derivative of the wheels' references: against a central difference of the references
    along V(t) = V + a t (exact for a linear map, to rounding)."""
    delta, a, h = math.radians(delta_deg), 1.7, 1e-3
    rates = wheel_speed_references(a, delta, P)
    ahead = wheel_speed_references(V + a * h, delta, P)
    behind = wheel_speed_references(V - a * h, delta, P)
    for rate, up, down in zip(rates, ahead, behind):
        assert rate == pytest.approx((up - down) / (2 * h), rel=1e-9)
