"""The compiled MLP forward pass, the weights file checks and Levenberg-Marquardt training."""
import numpy as np
import pytest

from ev_controllers.neural import WORK_SIZE, Mlp, NetworkError, load_mlp, mlp_forward, train_lm


def _random_net(rng, sizes=(4, 10, 10, 3)):
    w = tuple(rng.normal(size=(sizes[k + 1], sizes[k])) for k in range(len(sizes) - 1))
    b = tuple(rng.normal(size=sizes[k + 1]) for k in range(len(sizes) - 1))
    return Mlp(sizes, rng.uniform(0.5, 2.0, sizes[0]), w, b, {})


def test_compiled_forward_equals_numpy_forward():
    rng = np.random.default_rng(0)
    net = _random_net(rng)
    table = net.table()
    x = rng.normal(size=(50, 4)) * 3
    y = np.zeros(3)
    ref = net.forward(x)
    for i in range(50):
        mlp_forward(table, x[i], y, np.zeros(WORK_SIZE))
        # same operations in a different summation order: agreement to rounding
        np.testing.assert_allclose(y, ref[i], rtol=1e-12, atol=1e-12)


def test_lm_fits_a_smooth_function_and_is_reproducible():
    """LM on a 1-6-1 net fits sin on [-pi, pi] far better than a line, and the same seed
    gives the same weights bit for bit."""
    x = np.linspace(-np.pi, np.pi, 200)[:, None]
    d = np.sin(x)
    a = train_lm(x, d, (1, 6, 1), np.ones(1), seed=1, iterations=60)
    b = train_lm(x, d, (1, 6, 1), np.ones(1), seed=1, iterations=60)
    assert all(np.array_equal(p, q) for p, q in zip(a.net.weights, b.net.weights))
    # the best straight line leaves an MSE of ~0.19; a 6-neuron net reaches < 1e-4
    assert a.mse_history[-1] < 1e-4
    assert all(h1 <= h0 for h0, h1 in zip(a.mse_history, a.mse_history[1:]))


def test_weights_file_checks(tmp_path):
    rng = np.random.default_rng(1)
    path = tmp_path / 'net.npz'
    _random_net(rng).save(path)
    assert load_mlp(path, (4, 10, 10, 3)).sizes == (4, 10, 10, 3)
    with pytest.raises(NetworkError, match='network 4-10-10-3, expected 4-8-3'):
        load_mlp(path, (4, 8, 3))
    path.write_bytes(b'\x00' * 20)
    with pytest.raises(NetworkError, match='unreadable'):
        load_mlp(path, (4, 10, 10, 3))
    with pytest.raises(NetworkError, match='not found'):
        load_mlp(tmp_path / 'missing.npz', (4, 10, 10, 3))
