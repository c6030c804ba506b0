"""The PI speed controller against closed forms: its unsaturated response, the clamping rule,
and the windup it prevents on an integrator plant."""
import math

import pytest

from ev_controllers.params import SpeedPiParams
from ev_controllers.speed import SpeedPi

P = SpeedPiParams(kp_n_m_s_per_rad=45.0, ki_n_m_per_rad=564.0, torque_limit_n_m=150.0)
TC = 1e-3


def test_unsaturated_output_is_kp_e_plus_ki_sum():
    """Constant error e: T*[k] = kp e + ki tc k e (forward Euler, integral before the update)."""
    pi = SpeedPi(P, TC)
    e = 0.5
    for k in range(50):
        assert pi.step(10.0 + e, 10.0) == pytest.approx(45.0 * e + 564.0 * TC * k * e,
                                                         rel=1e-12)


def test_clamping_keeps_integral_below_limit():
    """A large error for a long time: the output sits at the limit and the integral stops
    growing at the limit (it grows only while kp e + I < T_max)."""
    pi = SpeedPi(P, TC)
    for _ in range(5000):
        assert pi.step(100.0, 0.0) == 150.0
        assert pi.integral_n_m <= 150.0


def _integrator_overshoot(pi_cls_step) -> float:
    """J dw/dt = T on a 0 -> 50 rad/s step, J = 0.902 kg m2 (exact for a held torque)."""
    j, w, w_max = 0.902, 0.0, 0.0
    for _ in range(3000):
        w += pi_cls_step(50.0, w) * TC / j
        w_max = max(w_max, w)
    return (w_max - 50.0) / 50.0


def test_anti_windup_beats_naive_windup():
    """The same PI without the clamping rule (integrating while saturated) overshoots far more
    after a long saturation: that is the windup the rule removes."""
    clamped = SpeedPi(P, TC)

    class Naive:
        integral = 0.0

        def step(self, ref, w):
            e = ref - w
            u = P.kp_n_m_s_per_rad * e + self.integral
            self.integral += P.ki_n_m_per_rad * TC * e
            return min(max(u, -150.0), 150.0)

    over_clamped = _integrator_overshoot(clamped.step)
    over_naive = _integrator_overshoot(Naive().step)
    assert over_naive > 3 * over_clamped
    assert over_clamped < 0.10      # a double pole at w_n with kp's zero: ~7 % unsaturated


def test_nan_measurement_is_rejected():
    with pytest.raises(ValueError, match='non-finite'):
        SpeedPi(P, TC).step(1.0, math.nan)
