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
    """LM on a 1-6-1 net fits sin on [-pi, pi], checked on the net itself rather than on the
    trainer's own record: on points between the training points its error against sin is
    far below that of the best straight line (least squares, np.polyfit, a second method),
    and the same seed gives the same weights bit for bit."""
    x = np.linspace(-np.pi, np.pi, 200)[:, None]
    d = np.sin(x)
    a = train_lm(x, d, (1, 6, 1), np.ones(1), seed=1, iterations=60)
    b = train_lm(x, d, (1, 6, 1), np.ones(1), seed=1, iterations=60)
    assert all(np.array_equal(p, q) for p, q in zip(a.net.weights, b.net.weights))
    x_mid = 0.5 * (x[1:] + x[:-1])           # never seen in training
    net_mse = float(np.mean((a.net.forward(x_mid) - np.sin(x_mid)) ** 2))
    line = np.polyval(np.polyfit(x[:, 0], d[:, 0], 1), x_mid[:, 0])
    line_mse = float(np.mean((line - np.sin(x_mid[:, 0])) ** 2))
    # the line leaves ~0.19; six tanh neurons on a smooth function reach < 1e-4 (measured
    # ~1e-5): three orders of magnitude, which no under-trained net reaches
    assert line_mse > 0.15 and net_mse < 1e-4
    # and the trainer's record agrees with that (its last MSE is the fit's on x)
    train_mse = float(np.mean((a.net.forward(x) - d) ** 2))
    assert a.mse_history[-1] == pytest.approx(train_mse, rel=1e-6)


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
