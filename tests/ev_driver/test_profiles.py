"""Routes and traces: the paper's Table 2, the shipped cycles against their provenance, and
named errors for bad files."""
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from ev_driver.driver import Driver
from ev_driver.profiles import DATA_DIR, ProfileError, load_profile, load_route, load_trace

KMH = 1 / 3.6


@pytest.fixture(scope='module')
def route():
    return load_profile('paper_route')


@pytest.mark.parametrize('t,speed_kmh,steer_deg,grade_pct', [
    (1.0, 35.0, 0.0, 0.0),     # halfway up the 0 -> 70 km/h start ramp
    (3.0, 70.0, 0.0, 0.0), (6.0, 50.0, 7.0, 0.0), (10.0, 70.0, 0.0, 0.0),
    (15.0, 50.0, -7.0, 0.0), (18.0, 40.0, 0.0, 10.0), (19.5, 50.0, 0.0, 0.0)])
def test_paper_route_is_table_2(route, t, speed_kmh, steer_deg, grade_pct):
    sp = route.setpoint(t)
    assert sp.speed_m_per_s == pytest.approx(speed_kmh * KMH, rel=1e-12)
    assert sp.steering_angle_rad == pytest.approx(math.radians(steer_deg), abs=1e-15)
    assert math.tan(sp.grade_rad) == pytest.approx(grade_pct / 100, abs=1e-15)


def test_paper_route_distance_is_290_m(route):
    """Closed form of the reference: 2 s ramp to 70 km/h, then held phases:
    (1 + 2) s at 70 + 5.5 s at 50 + 2.5 s at 70 + 5.5 s at 50 + 1.5 s at 40 + 1 s at 50."""
    closed = (1.0 * 70 + 2.0 * 70 + 5.5 * 50 + 2.5 * 70 + 5.5 * 50 + 1.5 * 40 + 1.0 * 50) * KMH
    t = np.arange(0, 20, 1e-3) + 0.5e-3          # midpoint rule, exact on the linear ramp
    numeric = sum(route.setpoint(x).speed_m_per_s for x in t) * 1e-3
    assert numeric == pytest.approx(closed, rel=1e-9)
    assert closed == pytest.approx(290.0, rel=0.002)


def test_reference_steps(route):
    assert [round(s[0], 6) for s in route.reference_steps()] == [4.0, 9.5, 12.0, 17.5, 19.0]


def test_driver_command_channels(route):
    cmd = Driver(route).command(6.0)
    assert cmd == [50 * KMH, math.radians(7.0), 0.0, 0.0, 0.0, 0.0, 0.0]


def test_shipped_cycles_match_provenance_checksums():
    for line in (DATA_DIR / 'SHA256SUMS').read_text().splitlines():
        digest, name = line.split()
        assert hashlib.sha256((DATA_DIR / name).read_bytes()).hexdigest() == digest, name


def test_wltc_class3b_distance_and_interpolation():
    """SOURCE.md: 1801 samples, 23.2663 km by the trapezoid rule; linear between samples."""
    tr = load_profile('wltc_class3b')
    assert len(tr.time_s) == 1801 and tr.duration_s == 1800.0
    assert np.trapezoid(tr.speed_m_per_s, tr.time_s) == pytest.approx(23266.3, abs=0.5)
    j = 300
    mid = 0.5 * (tr.speed_m_per_s[j] + tr.speed_m_per_s[j + 1])
    assert tr.setpoint(j + 0.5).speed_m_per_s == pytest.approx(mid, rel=1e-12)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_route_with_time_going_backwards_is_named(tmp_path):
    text = (DATA_DIR / 'paper_route.yaml').read_text().replace('t_end_s: 9.5', 't_end_s: 3.5')
    with pytest.raises(ProfileError, match=r'phases\[2\].t_end_s: time must increase'):
        load_route(_write(tmp_path, 'r.yaml', text))


def test_route_with_unknown_key_is_named(tmp_path):
    text = (DATA_DIR / 'paper_route.yaml').read_text().replace('grade_percent: 10.0',
                                                                'grade_pct: 10.0')
    with pytest.raises(ProfileError, match='unknown parameter phases.5..grade_pct'):
        load_route(_write(tmp_path, 'r.yaml', text))


def test_unknown_route_name_lists_the_shipped_ones():
    with pytest.raises(ProfileError, match="unknown route or cycle 'paper_rout'.*paper_route"):
        load_profile('paper_rout')
    with pytest.raises(ProfileError, match='not found'):
        load_profile('/nonexistent/route.yaml')


def test_trace_with_time_going_backwards_names_the_line(tmp_path):
    p = _write(tmp_path, 'c.csv', 'time_s,speed_kmh\n0,0\n1,5\n1,6\n')
    with pytest.raises(ProfileError, match=r'c.csv:4: time must increase'):
        load_trace(p)
    with pytest.raises(ProfileError, match='header'):
        load_trace(_write(tmp_path, 'd.csv', 'seconds,kmh\n0,0\n'))


# --- per-wheel surfaces -------------------------------------------------------------------
ICE = 4          # SURFACE_NAMES.index('ice')
DRY = 1


def test_mu_split_gives_each_wheel_its_surface():
    sp = load_profile('mu_split_start').setpoint(2.0)
    assert sp.surface_indices == (ICE, DRY, ICE, DRY)          # fl fr rl rr


def test_a_patch_covers_only_its_wheels_and_its_window():
    route = load_profile('paper_route_ice_patch')
    assert route.setpoint(2.4999).surface_indices == (0, 0, 0, 0)
    assert route.setpoint(2.5).surface_indices == (ICE, 0, 0, 0)
    assert route.setpoint(3.4999).surface_indices == (ICE, 0, 0, 0)
    assert route.setpoint(3.5).surface_indices == (0, 0, 0, 0)
    # everything else is the paper's route
    for t in (1.0, 3.0, 6.0, 18.0):
        a, b = route.setpoint(t), load_profile('paper_route').setpoint(t)
        assert (a.speed_m_per_s, a.steering_angle_rad, a.grade_rad) == \
            (b.speed_m_per_s, b.steering_angle_rad, b.grade_rad)


@pytest.mark.parametrize('edit,message', [
    (lambda t: t.replace('surface: {fl: ice, rl: ice, fr: dry, rr: dry}',
                         'surface: {fl: ice, rl: ice, fr: dry}', 1),
     r'phases\[0\].surface: a per-wheel surface names every wheel'),
    (lambda t: t.replace('fr: dry, rr: dry}', 'fr: dry, rr: gravel}', 1),
     r"phases\[0\].surface: unknown surface 'gravel' for wheel rr"),
    (lambda t: t + 'patches:\n  - {wheels: [fx], surface: ice, t_start_s: 1, t_end_s: 2}\n',
     r"patches\[0\].wheels: unknown wheel 'fx'"),
    (lambda t: t + 'patches:\n  - {wheels: [fl], surface: ice, t_start_s: 9, t_end_s: 11}\n',
     r'patches\[0\].t_end_s: the patch \[9.0, 11.0\) s ends after the route \(10.0 s\)'),
    (lambda t: t + 'patches:\n  - {wheels: [fl], surface: ice, t_start_s: 2, t_end_s: 1}\n',
     r'patches\[0\].t_end_s: need 0 <= t_start_s < t_end_s'),
    (lambda t: t + 'patches:\n  - {wheels: [fl], surface: ice, t_start_s: 1, t_stop_s: 2}\n',
     r'unknown parameter patches\[0\].t_stop_s'),
])
def test_bad_per_wheel_surfaces_are_named(tmp_path, edit, message):
    text = edit((DATA_DIR / 'mu_split_start.yaml').read_text())
    with pytest.raises(ProfileError, match=message):
        load_route(_write(tmp_path, 'r.yaml', text))
