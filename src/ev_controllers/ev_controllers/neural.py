"""Multilayer perceptrons of the rig: evaluated by a compiled forward pass, trained in torch by
Levenberg-Marquardt.

Network (paper 3.1): inputs scaled x_n = x / s, hidden layers h_l = logsig(W_l h_{l-1} + b_l)
with logsig(a) = 1 / (1 + e^-a), a linear output layer y = W_L h_{L-1} + b_L.

Table layout (a switching law's ``table``, ev_common.switching): [n_layers, sizes (n_layers+1),
input scales (sizes[0]), then per layer W (row-major, out x in) and b]. The same table drives
:func:`mlp_forward` in the kernel (DTNC) and in the speed loop (ANN speed controller).

Training (:func:`train_lm`): mean squared error E = 1/N sum (d - y)^2 (paper eq 23) minimised
by Levenberg-Marquardt, as MATLAB's trainlm does it (Hagan and Menhaj 1994): with the Jacobian
J of the residuals r = y - d over the weights w,

    (J^T J + mu I) dw = -J^T r,   accept if E falls (mu <- mu / 10), else mu <- 10 mu,

stopping after ``iterations`` accepted steps or when mu exceeds 1e10. Float64, one torch
thread and an explicit torch.Generator seed: the same data and seed give the same weights.
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from ev_common.jit import jit


class NetworkError(ValueError):
    """A weights file is missing, unreadable or not the network the controller expects."""


#: Size of the scratch array :func:`mlp_forward` needs (two layer buffers of up to 64).
WORK_SIZE = 128


@jit
def mlp_forward(table, x, out, work):
    """Forward pass of the network in ``table`` on inputs ``x``; outputs into ``out``.
    ``work`` (WORK_SIZE floats) is the caller's scratch: nothing is allocated per call, which
    matters in the kernel (one call per switching period)."""
    n_layers = int(table[0])
    n_in = int(table[1])
    pos = 2 + n_layers + n_in
    buf_a = work[:64]
    buf_b = work[64:]
    for i in range(n_in):
        buf_a[i] = x[i] / table[2 + n_layers + i]
    width = n_in
    for layer in range(n_layers):
        n_out = int(table[2 + layer])
        w0 = pos
        b0 = pos + n_out * width
        for o in range(n_out):
            acc = table[b0 + o]
            row = w0 + o * width
            for i in range(width):
                acc += table[row + i] * buf_a[i]
            if layer < n_layers - 1:
                acc = 1.0 / (1.0 + math.exp(-acc))
            buf_b[o] = acc
        pos = b0 + n_out
        for o in range(n_out):
            buf_a[o] = buf_b[o]
        width = n_out
    for o in range(width):
        out[o] = buf_a[o]


@dataclasses.dataclass(frozen=True)
class Mlp:
    """Layer sizes (inputs first), input scales and the layers' (W, b)."""

    sizes: tuple[int, ...]
    input_scale: np.ndarray
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    info: dict

    def table(self) -> np.ndarray:
        parts = [[len(self.sizes) - 1, *self.sizes], self.input_scale]
        for w, b in zip(self.weights, self.biases):
            parts += [w.ravel(), b]
        return np.concatenate([np.asarray(p, dtype=float) for p in parts])

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Vectorised forward pass (N x inputs -> N x outputs), for analysis and tests."""
        h = np.asarray(x, dtype=float) / self.input_scale
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w.T + b
            if k < len(self.weights) - 1:
                with np.errstate(over='ignore'):     # exp overflow -> logsig 0, as compiled
                    h = 1.0 / (1.0 + np.exp(-h))
        return h

    def save(self, path: Path) -> None:
        arrays = {f'w{k}': w for k, w in enumerate(self.weights)}
        arrays.update({f'b{k}': b for k, b in enumerate(self.biases)})
        np.savez(path, sizes=np.asarray(self.sizes), input_scale=self.input_scale,
                 info=json.dumps(self.info, sort_keys=True), **arrays)


def load_mlp(path: str | Path, sizes: tuple[int, ...]) -> Mlp:
    """A shipped weights file of a network of layer ``sizes``; errors name the file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            got = tuple(int(s) for s in f['sizes'])
            n = len(got) - 1
            weights = tuple(np.array(f[f'w{k}'], dtype=float) for k in range(n))
            biases = tuple(np.array(f[f'b{k}'], dtype=float) for k in range(n))
            scale = np.array(f['input_scale'], dtype=float)
            info = json.loads(str(f['info']))
    except FileNotFoundError:
        raise NetworkError(f'weights file {path}: not found (train it: python -m '
                           f'ev_rig.train --help)') from None
    except Exception as exc:        # zip, key, value and json errors alike: a corrupt file
        raise NetworkError(f'weights file {path}: unreadable ({type(exc).__name__}: '
                           f'{exc})') from None
    if got != tuple(sizes):
        raise NetworkError(f'weights file {path}: network {"-".join(map(str, got))}, expected '
                           f'{"-".join(map(str, sizes))}')
    for k, (w, b) in enumerate(zip(weights, biases)):
        if w.shape != (sizes[k + 1], sizes[k]) or b.shape != (sizes[k + 1],):
            raise NetworkError(f'weights file {path}: layer {k} has W {w.shape} and b '
                               f'{b.shape}, expected ({sizes[k + 1]}, {sizes[k]}) and '
                               f'({sizes[k + 1]},)')
    if scale.shape != (sizes[0],) or not np.all(scale > 0):
        raise NetworkError(f'weights file {path}: input_scale must be {sizes[0]} positive '
                           f'numbers, got {scale}')
    if not all(np.all(np.isfinite(a)) for a in (*weights, *biases)):
        raise NetworkError(f'weights file {path}: non-finite weights')
    if max(sizes) > 64:
        raise NetworkError(f'weights file {path}: layers wider than 64 (mlp_forward buffers)')
    return Mlp(tuple(sizes), scale, weights, biases, info)


@dataclasses.dataclass(frozen=True)
class TrainResult:
    net: Mlp
    mse_history: tuple[float, ...]
    accepted_steps: int


def train_lm(x: np.ndarray, d: np.ndarray, sizes: tuple[int, ...], input_scale: np.ndarray,
             seed: int, iterations: int, info: dict | None = None,
             mu0: float = 1e-3) -> TrainResult:
    """Levenberg-Marquardt training (module docstring) of an MLP of ``sizes`` on inputs ``x``
    (N x sizes[0]) and targets ``d`` (N x sizes[-1])."""
    import torch
    from torch.func import jacfwd

    torch.set_num_threads(1)            # a fixed reduction order: reproducible sums
    gen = torch.Generator().manual_seed(seed)
    xs = torch.as_tensor(np.asarray(x, float) / input_scale, dtype=torch.float64)
    dt = torch.as_tensor(np.asarray(d, float), dtype=torch.float64)
    shapes = [((sizes[k + 1], sizes[k]), (sizes[k + 1],)) for k in range(len(sizes) - 1)]
    chunks = []
    for (o, i), _b in shapes:           # uniform init in +/- 1/sqrt(fan-in)
        lim = 1.0 / math.sqrt(i)
        chunks.append((torch.rand(o * i, generator=gen, dtype=torch.float64) * 2 - 1) * lim)
        chunks.append((torch.rand(o, generator=gen, dtype=torch.float64) * 2 - 1) * lim)
    w = torch.cat(chunks)

    def unpack(wv):
        out, pos = [], 0
        for (o, i), _b in shapes:
            out.append((wv[pos:pos + o * i].reshape(o, i), wv[pos + o * i:pos + o * i + o]))
            pos += o * i + o
        return out

    def residual(wv):
        h = xs
        layers = unpack(wv)
        for k, (wk, bk) in enumerate(layers):
            h = h @ wk.T + bk
            if k < len(layers) - 1:
                h = torch.sigmoid(h)
        return (h - dt).reshape(-1)

    mu = mu0
    r = residual(w)
    mse = float(r @ r) / r.numel()
    history = [mse]
    eye = torch.eye(w.numel(), dtype=torch.float64)
    accepted = 0
    while accepted < iterations and mu < 1e10:
        jac = jacfwd(residual)(w)
        a = jac.T @ jac
        g = jac.T @ r
        while mu < 1e10:
            step = torch.linalg.solve(a + mu * eye, -g)
            r_new = residual(w + step)
            mse_new = float(r_new @ r_new) / r_new.numel()
            if mse_new < mse:
                w, r, mse = w + step, r_new, mse_new
                mu = max(mu / 10.0, 1e-12)
                accepted += 1
                history.append(mse)
                break
            mu *= 10.0
    layers = unpack(w)
    net = Mlp(tuple(sizes), np.asarray(input_scale, float),
              tuple(wk.numpy().copy() for wk, _b in layers),
              tuple(bk.numpy().copy() for _w, bk in layers),
              {**(info or {}), 'seed': seed, 'iterations': accepted, 'mse': mse,
               'algorithm': 'levenberg-marquardt'})
    return TrainResult(net, tuple(history), accepted)
