"""Magnetic saturation of the main inductance (ev_plant.motor, saturation.plant.yaml) against
independent references: the linear machine, the configured magnetising curve reached through
the machine's own equations at no load, and the energy balance."""
import dataclasses
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_plant import laws
from ev_plant.motor import currents, flux_derivative, pack_motor
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput


@pytest.fixture(scope='module')
def saturating():
    return load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'saturation.plant.yaml')))


def test_a_straight_curve_of_slope_l_m_is_the_linear_machine():
    """A one-segment curve of slope L_m is the linear machine: the currents from the
    leakage-and-main-path split equal L^-1 psi to rounding (1e-11 of the currents), at random
    flux linkages up to ~1000 A."""
    m = load_plant_params().motor
    straight = dataclasses.replace(m, magnetising_current_a=(0.0, 1e4),
                                   magnetising_flux_wb=(0.0, 1e4 * m.l_m_h))
    lin, sat = pack_motor(m, 0.32), pack_motor(straight, 0.32)
    rng = np.random.default_rng(7)
    for psi in rng.normal(size=(20, 4)):
        a, b = np.array(currents(*psi, lin)), np.array(currents(*psi, sat))
        np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-11 * np.max(np.abs(a)))


def _no_load_point(mp, v_peak_v, f_hz, t_end_s=2.0, h_s=1e-4):
    """The motor on a balanced sine of ``v_peak_v`` at ``f_hz``, its rotor held at the
    synchronous speed (no slip: the rotor current dies out), RK4 to ``t_end_s``; returns
    (|i_s|, |psi_r|) at the end: the magnetising current and the main flux."""
    w = 2.0 * np.pi * f_hz
    omega_m = w / mp[5]                     # MP_P: the pole pairs
    y = np.zeros(4)

    def f(t, y):
        i = currents(*y, mp)
        d = flux_derivative(*y, *i, v_peak_v * np.cos(w * t), v_peak_v * np.sin(w * t),
                            omega_m, mp)
        return np.array(d[:4])
    n = int(round(t_end_s / h_s))
    for k in range(n):
        t = k * h_s
        k1 = f(t, y)
        k2 = f(t + h_s / 2, y + h_s / 2 * k1)
        k3 = f(t + h_s / 2, y + h_s / 2 * k2)
        k4 = f(t + h_s, y + h_s * k3)
        y = y + h_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    isa, isb, ira, irb = currents(*y, mp)
    assert np.hypot(ira, irb) < 1e-3 * np.hypot(isa, isb)      # settled: the cage is idle
    return float(np.hypot(isa, isb)), float(np.hypot(y[2], y[3]))


@pytest.mark.parametrize('psi_s_wb', [0.5, 0.95, 1.2, 1.4])
def test_the_no_load_magnetising_curve_is_the_configured_one(saturating, psi_s_wb):
    """At no load (rotor at synchronous speed) the cage carries no current, the magnetising
    current is the stator's and the main flux the rotor's linkage: the pair lies on the
    configured curve (np.interp of its breakpoints, an independent reading) within 1e-4 Wb
    (the settling of the rotor flux after 2 s, ~7 tau_r). The supply: |v| = w |psi_s|
    + R_s |i_s|, at 50 Hz, from below the knee (0.5 Wb) to deep saturation (1.4 Wb)."""
    m = saturating.motor
    mp = pack_motor(m, 0.32)
    i_m, psi_m = _no_load_point(mp, 2 * np.pi * 50.0 * psi_s_wb, 50.0)
    assert psi_m == pytest.approx(np.interp(i_m, m.magnetising_current_a,
                                            m.magnetising_flux_wb), abs=1e-4)
    # and the linear machine would need less current for the same stator flux above the knee
    if psi_s_wb > 1.0:
        i_lin, _ = _no_load_point(pack_motor(load_plant_params().motor, 0.32),
                                  2 * np.pi * 50.0 * psi_s_wb, 50.0)
        assert i_m > 1.3 * i_lin     # 1.36 x at 1.2 Wb, 2.2 x at 1.4 Wb by the curve


def test_the_energy_balance_closes_with_saturation(saturating):
    """A V/f start over-fluxed by 40 % (deep in the curve's knee): battery = losses + stored
    energy, the stored field energy taken as the leakages' plus the main path's
    int |i_m| d|psi_m|; the residual stays within 1e-5 of the terminal energy, as for the
    linear machine (RK4's error at h = ts on this start: ~2e-6)."""
    p = saturating
    plant = Plant(p)
    x0 = plant.state.copy()
    up = laws.vf_sigma_delta(0.0, 20.0, 0.3, 1.4 * laws.RATED_VOLTS_PER_HZ, 10.0, p.sim.ts_s)
    plant.advance(up, up.copy(), RoadInput.flat(p.tyre), n_ticks=400)
    led = plant.energy_ledger(since=x0)
    assert led.delta_magnetic_j > 0.0
    assert abs(led.residual_j / led.terminal_out_j) < 1e-5


@pytest.mark.parametrize('current,flux,match', [
    ([0.0, 10.0, 5.0], [0.0, 0.5, 0.9], 'magnetising_current_a: must increase strictly'),
    ([0.0, 10.0, 20.0], [0.0, 0.9, 0.8], 'magnetising_flux_wb: must increase strictly'),
    ([1.0, 10.0], [0.0, 0.9], r'must start at \(0 A, 0 Wb\)'),
    ([0.0, 10.0], [0.0, 0.5, 0.9], 'needs one value per magnetising current'),
])
def test_a_curve_that_is_not_a_magnetising_curve_is_a_named_error(tmp_path, current, flux,
                                                                   match):
    bad = tmp_path / 'bad.plant.yaml'
    bad.write_text('plant:\n  ros__parameters:\n    motor:\n'
                   f'      magnetising_current_a: {current}\n'
                   f'      magnetising_flux_wb: {flux}\n')
    with pytest.raises(ConfigError, match=match):
        load_plant_params(os.pathsep.join([str(config_dir() / 'plant.yaml'), str(bad)]))
