"""The kernel's compilation without numba's reference counting (ev_common.jit): what it forbids.

A function compiled without NRT that returned an array would hand its caller a reference it
never took (numba lets such a function return only one of its arguments), and the caller's
release would free the array early; one with NRT that returned a new array to a caller
without NRT would leak it, never released. So no compiled function of the rig returns an array,
in any specialisation: each is checked after the runs that compile them.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numba as nb
import numpy as np
import pytest
from numba.core import types
from numba.core.registry import CPUDispatcher

from ev_common.jit import jit_nrt

REPO = Path(__file__).resolve().parents[2]
RIG_PACKAGES = ('ev_common', 'ev_plant', 'ev_controllers', 'ev_driver', 'ev_rig')


def _holds_array(t: types.Type) -> bool:
    """An array, or a tuple with one inside (the containers a function without NRT can
    return: lists and dicts need NRT)."""
    if isinstance(t, types.Array):
        return True
    if isinstance(t, types.BaseTuple):
        return any(_holds_array(x) for x in t.types)
    return False


def _rig_dispatchers() -> dict[str, CPUDispatcher]:
    found = {}
    for name, mod in list(sys.modules.items()):
        if mod is None or name.split('.')[0] not in RIG_PACKAGES:
            continue
        for obj in vars(mod).values():
            if isinstance(obj, CPUDispatcher):
                found[f'{obj.py_func.__module__}.{obj.py_func.__qualname__}'] = obj
    return found


def test_the_check_sees_an_array_returned_by_a_function_without_nrt():
    # the positive control: numba allows a function without NRT to return its argument
    echo = nb.njit(_nrt=False)(lambda a: a)
    echo(np.zeros(2))
    ret = echo.nopython_signatures[0].return_type
    assert _holds_array(ret)
    assert _holds_array(types.Tuple((types.float64, ret)))
    assert not _holds_array(types.UniTuple(types.float64, 5))


def test_a_function_that_allocates_needs_nrt():
    # the error a contributor sees, and the setting that takes it away
    def scratch(n):
        return np.zeros(n).sum()
    with pytest.raises(nb.core.errors.TypingError, match='zeros'):
        nb.njit(_nrt=False)(scratch)(3)
    assert jit_nrt(scratch)(3) == 0.0


def compile_everything_and_check() -> dict:
    """In a process with an empty cache (so that every function compiles here and its
    dispatcher holds its specialisations; one loaded from the cache as a callee's part does
    not): the warm-up, then runs of every law and speed loop. Returns
    the functions checked, those of them without NRT, and the specialisations that return
    arrays."""
    import tempfile

    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    from ev_rig.compose.warmup import warm_up
    warm_up()
    with tempfile.TemporaryDirectory() as tmp:
        for mechanics, torque, speed in (('vehicle', 'dtc', 'pi'), ('motor_only', 'dtfc', 'fl'),
                                         ('motor_only', 'dtnc', 'ann')):
            r = resolve(Scenario(mechanics=mechanics, duration_s=0.02, torque_controller=torque,
                                 speed_controller=speed))
            run(r, Path(tmp) / f'{torque}.mcap', progress=False)
    checked, without_nrt, bad = set(), set(), []
    for name, disp in _rig_dispatchers().items():
        for sig in disp.nopython_signatures:
            checked.add(name)
            if disp.targetoptions.get('_nrt', True) is False:
                without_nrt.add(name)
            if _holds_array(sig.return_type):
                bad.append(f'{name}{sig}')
    return {'checked': sorted(checked), 'without_nrt': sorted(without_nrt), 'bad': bad}


def test_no_compiled_function_returns_an_array(tmp_path):
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path / 'numba')}
    proc = subprocess.run([sys.executable, '-m', 'tests.ev_common.test_jit'], env=env,
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not out['bad'], f'compiled functions that return arrays: {out["bad"]}'
    # the check saw the kernel and the laws' parts, not an empty set, and both kinds
    for hot in ('ev_plant.kernel.derivative', 'ev_plant.kernel.rk4_step',
                'ev_plant.kernel.measure', 'ev_plant.mechanics.magic_formula',
                'ev_controllers.dtc.dtc_estimate', 'ev_controllers.dtfc.dtfc_law'):
        assert hot in out['without_nrt'], hot
    for with_nrt in ('ev_plant.kernel.advance_tick', 'ev_controllers.dtnc.dtnc_law',
                     'ev_rig.compose.tick.fill_tick_frames'):
        assert with_nrt in out['checked'] and with_nrt not in out['without_nrt'], with_nrt


if __name__ == '__main__':
    print(json.dumps(compile_everything_and_check()))
