"""The compiled fuzzy stages against scikit-fuzzy's own inference (the reference)."""
import numpy as np
import pytest

from ev_controllers import fuzzy
from ev_controllers.dtc import SWITCHING_TABLE

#: Bilinear interpolation of a centroid surface on the 81-point grid: the surface is piecewise
#: smooth with kinks along the set breakpoints, where a cell's interpolation misses by up to
#: ~0.007 (measured over 2000 random points). 0.01 is 0.75 % of the output range (-2/3, 2/3)
#: and far below the 0.25 gap between the stage-2 thresholds and the surface's extremes.
SURFACE_TOL = 0.01


@pytest.fixture(scope='module')
def dtfc_surface():
    surface, thresholds = fuzzy.load_surface(fuzzy.data_file('dtfc_surface_paper.npz'),
                                             'dtfc_torque_combiner', 3)
    return surface, thresholds


def test_dtfc_surface_matches_skfuzzy_at_random_points(dtfc_surface):
    surface, _t = dtfc_surface
    sim, _u = fuzzy.torque_combiner_system('paper')
    rng = np.random.default_rng(11)
    # beyond the grid too: the sets are flat there, so clamping must be exact
    e1, e2 = rng.uniform(-3.0, 3.0, (2, 400))
    err = np.abs(surface(e1, e2) - fuzzy.evaluate_torque_combiner(sim, e1, e2))
    assert err.max() <= SURFACE_TOL


def test_table1_corners_are_the_paper_rules(dtfc_surface):
    surface, _t = dtfc_surface
    # where one rule fires alone (errors beyond z), the centroid of its output set: P 2/3,
    # N -2/3, Z 0; (P, N) -> N and (N, P) -> Z as printed in Table 1
    assert surface(2.0, 2.0) == pytest.approx(2 / 3, abs=1e-3)
    assert surface(-2.0, -2.0) == pytest.approx(-2 / 3, abs=1e-3)
    assert surface(2.0, -2.0) == pytest.approx(-2 / 3, abs=1e-3)
    assert surface(-2.0, 2.0) == pytest.approx(0.0, abs=1e-3)


def test_shipped_surface_is_the_definition():
    """The shipped file is what the scikit-fuzzy definition compiles to today."""
    shipped, t_shipped = fuzzy.load_surface(fuzzy.data_file('dtfc_surface_paper.npz'),
                                            'dtfc_torque_combiner', 3)
    fresh, t_fresh = fuzzy.build_dtfc_surface('paper', n=shipped.n)
    np.testing.assert_allclose(shipped.values, fresh.values, atol=1e-12)
    np.testing.assert_allclose(t_shipped, t_fresh, atol=1e-12)


def test_stage2_thresholds_equal_max_firing_inference(dtfc_surface):
    _s, (t_lo, t_hi, phi0) = dtfc_surface
    rng = np.random.default_rng(5)
    for e_phi, e_t, sector in zip(rng.uniform(-0.03, 0.03, 150), rng.uniform(-0.8, 0.8, 150),
                                  rng.integers(1, 7, 150)):
        c_t = 1 if e_t > t_hi else (-1 if e_t <= t_lo else 0)
        c_phi = 1 if e_phi > phi0 else 0
        assert SWITCHING_TABLE[c_phi, c_t + 1, sector - 1] == \
            fuzzy.selector_by_rules(e_phi, e_t, int(sector))


def test_speed_surface_matches_skfuzzy_at_random_points():
    surface, _t = fuzzy.load_surface(fuzzy.data_file('fl_speed_surface.npz'), 'fuzzy_pi_speed')
    sim, _u = fuzzy.speed_system()
    rng = np.random.default_rng(2)
    e, de = rng.uniform(-1.2, 1.2, (2, 400))
    assert np.abs(surface(e, de) - fuzzy.evaluate_speed(sim, e, de)).max() <= SURFACE_TOL
    # odd symmetry of the MacVicar-Whelan rule base: f(-e, -de) = -f(e, de)
    np.testing.assert_allclose(surface(-e, -de), -surface(e, de), atol=1e-9)


@pytest.mark.parametrize('mangle, message', [
    (lambda p: p.unlink(), 'not found'),
    (lambda p: p.write_bytes(b'not a zip file'), 'unreadable'),
    (lambda p: np.savez(p, lo=-2.0, hi=2.0, values=np.zeros((3, 4)), thresholds=np.zeros(3),
                        info='{"stage": "dtfc_torque_combiner"}'), 'square grid'),
    (lambda p: np.savez(p, lo=-2.0, hi=2.0, values=np.zeros((3, 3)), thresholds=np.zeros(3),
                        info='{"stage": "fuzzy_pi_speed"}'), "expected 'dtfc_torque_combiner'"),
])
def test_bad_surface_file_is_named(tmp_path, mangle, message):
    path = tmp_path / 'surface.npz'
    path.write_bytes(fuzzy.data_file('dtfc_surface_paper.npz').read_bytes())
    mangle(path)
    with pytest.raises(fuzzy.SurfaceError, match=message) as exc:
        fuzzy.load_surface(path, 'dtfc_torque_combiner', 3)
    assert str(path) in str(exc.value)
