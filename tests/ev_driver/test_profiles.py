"""Routes and traces: the paper's Table 2, the shipped cycles against their provenance, and
named errors for bad files."""
import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from ev_driver.driver import Driver
from ev_driver.profiles import (
    DATA_DIR,
    ProfileError,
    load_profile,
    load_route,
    load_trace,
    speed_rate_m_per_s2,
)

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
    cmd = Driver(route, 0.01).command(6.0)
    assert cmd == [50 * KMH, 0.0, math.radians(7.0), 0.0, 0.0, 0.0, 0.0, 0.0]


# --- the speed reference's rate over a vehicle period -------------------------------------
TV = 0.01


def _ramp_error(profile, t_j: float) -> float:
    """Largest |v(t_j) + a (t - t_j) - v(t)| over the period's 1 ms ticks (m/s)."""
    a = speed_rate_m_per_s2(profile, t_j, TV)
    v0 = profile.setpoint(t_j).speed_m_per_s
    return max(abs(v0 + a * (i * 1e-3) - profile.setpoint(t_j + i * 1e-3).speed_m_per_s)
               for i in range(10))


def test_the_rate_follows_a_trace_exactly_within_each_period():
    """WLTC 3b is linear between its 1 Hz samples and every 10 ms period lies in one segment:
    the rate is the segment's slope (closed form (v1 - v0) / 1 s) and the ramp it defines meets
    the trace at every tick (to rounding: 1e-12 m/s)."""
    tr = load_profile('wltc_class3b')
    for k in range(0, 180_000, 997):            # 181 periods spread over the cycle
        t_j = k * TV
        seg = int(t_j)
        slope = tr.speed_m_per_s[seg + 1] - tr.speed_m_per_s[seg]
        assert speed_rate_m_per_s2(tr, t_j, TV) == pytest.approx(slope, abs=1e-9)
        assert _ramp_error(tr, t_j) < 1e-12


def test_the_rate_follows_a_route_ramp_and_leaves_a_step_a_step(route):
    """The paper route's start ramp (0 -> 70 km/h over 2 s) has rate 35/3.6 m/s2 in each of
    its periods; a period that starts at a step (4 s) has rate 0 and the new speed; a route
    whose step falls inside a period holds that period (rate 0), the step landing at the next
    period's start."""
    assert speed_rate_m_per_s2(route, 1.0, TV) == pytest.approx(35 * KMH, rel=1e-12)
    assert speed_rate_m_per_s2(route, 1.99, TV) == pytest.approx(35 * KMH, rel=1e-9)
    assert _ramp_error(route, 1.99) < 1e-12
    assert speed_rate_m_per_s2(route, 2.0, TV) == 0.0
    assert speed_rate_m_per_s2(route, 3.99, TV) == 0.0       # ends at the step: 70 held
    assert speed_rate_m_per_s2(route, 4.0, TV) == 0.0
    assert route.setpoint(4.0).speed_m_per_s == pytest.approx(50 * KMH)
    off = load_profile(DATA_DIR / 'paper_route.yaml')
    off = dataclasses.replace(off, phases=(
        dataclasses.replace(off.phases[0], t_end_s=2.005, speed_ramp_s=2.005),
        *off.phases[1:]))
    # the ramp's end inside a period (a kink, not a step): the secant, which meets the route
    # at the period's end
    v_2 = 70 * KMH * 2.0 / 2.005
    assert speed_rate_m_per_s2(off, 2.0, TV) == pytest.approx((70 * KMH - v_2) / TV, rel=1e-9)
    stepped = dataclasses.replace(off, phases=(
        off.phases[0], dataclasses.replace(off.phases[1], t_end_s=4.005), *off.phases[2:]))
    assert speed_rate_m_per_s2(stepped, 4.0, TV) == 0.0      # the step at 4.005 s is inside
    assert stepped.setpoint(4.0).speed_m_per_s == pytest.approx(70 * KMH)
    assert stepped.setpoint(4.01).speed_m_per_s == pytest.approx(50 * KMH)


def test_a_step_in_a_csv_trace_is_a_step(tmp_path):
    """Two rows at one time are a step: the speed jumps there (right-continuous), a period
    that holds it has rate 0, a period that ends at it ramps to the speed before it."""
    tr = load_trace(_write(tmp_path, 's.csv',
                           'time_s,speed_m_per_s\n0,0\n1,1\n1.005,1\n1.005,5\n3,5\n'))
    assert tr.reference_steps() == [(1.005, 1.0, 5.0)]
    assert tr.setpoint(1.005).speed_m_per_s == 5.0
    assert tr.setpoint(1.004).speed_m_per_s == pytest.approx(1.0)
    assert speed_rate_m_per_s2(tr, 1.0, TV) == 0.0            # 1.005 s lies inside
    assert speed_rate_m_per_s2(tr, 0.99, TV) == pytest.approx(1.0, rel=1e-9)
    assert speed_rate_m_per_s2(tr, 0.995, TV) == pytest.approx(0.5, rel=1e-9)  # kink at 1 s
    assert Driver(tr, TV).command(1.0)[:2] == [tr.setpoint(1.0).speed_m_per_s, 0.0]
    ends = load_trace(_write(tmp_path, 'e.csv', 'time_s,speed_m_per_s\n0,0\n1,1\n1,5\n3,5\n'))
    assert speed_rate_m_per_s2(ends, 0.99, TV) == pytest.approx(1.0, rel=1e-9)   # to 1 m/s
    assert speed_rate_m_per_s2(ends, 1.0, TV) == 0.0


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


def test_wltc_class3b_three_times_is_the_cycle_end_to_end():
    """wltc_class3b_x3 (SOURCE.md): the single cycle's speeds three times over, t + 1800 k, the
    joins at standstill not doubled; three times its distance, and its twelve phases end
    where the copies' phases end."""
    one = load_profile('wltc_class3b')
    three = load_profile('wltc_class3b_x3')
    t1, v1 = np.asarray(one.time_s), np.asarray(one.speed_m_per_s)
    t3, v3 = np.asarray(three.time_s), np.asarray(three.speed_m_per_s)
    assert three.duration_s == 5400.0 and len(t3) == 3 * 1800 + 1
    for k in range(3):
        seg = slice(1800 * k, 1800 * k + 1801)
        assert np.array_equal(t3[seg], t1 + 1800.0 * k)
        assert np.array_equal(v3[seg], v1)
    assert np.trapezoid(v3, t3) == pytest.approx(3 * np.trapezoid(v1, t1), rel=1e-12)
    ends = [end for _name, _start, end in three.phases]
    assert ends == [end + 1800.0 * k for k in range(3) for _n, _s, end in one.phases]
    assert len(ends) == 12


def test_the_hill_climb_holds_a_10_percent_grade_for_a_minute():
    route = load_profile('hill_climb_10pct')
    assert route.duration_s == 60.0
    for t in (0.0, 30.0, 59.9):
        sp = route.setpoint(t)
        assert sp.grade_rad == pytest.approx(math.atan(0.10)) and sp.speed_m_per_s == \
            pytest.approx(150.0 / 3.6)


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
    p = _write(tmp_path, 'c.csv', 'time_s,speed_kmh\n0,0\n1,5\n0.5,6\n')
    with pytest.raises(ProfileError, match=r'c.csv:4: time must increase'):
        load_trace(p)
    p = _write(tmp_path, 'e.csv', 'time_s,speed_kmh\n0,0\n1,5\n1,6\n1,7\n')
    with pytest.raises(ProfileError, match=r'e.csv:5: a third sample at 1.0 s'):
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
