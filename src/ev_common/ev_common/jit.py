"""The compilation settings of the rig's kernels.

``error_model='numpy'``: a float division by zero gives inf/nan (caught by the plant's finiteness
check after each tick) instead of a per-division Python-style check that costs branches on
every operation of the hot loop. ``cache=True`` with one NUMBA_CACHE_DIR per run (scripts/env.sh)
lets every process reuse one compilation. No fastmath: results stay IEEE and bit-reproducible.

No reference counting (:data:`jit`, :data:`jit_inline`): the kernel's functions neither allocate
nor return arrays; they only read and write the arrays they are given. Compiled with numba's
runtime (NRT), each call of a function that takes arrays increments and decrements every array
argument's count with an atomic instruction on entry and exit, and each view it takes
(``mp[m]``) once more; numba's pruning pass removes such pairs only within simple control
flow. Measured (perf, this 2-core machine): NRT_incref/NRT_decref took 38 % of the vehicle
kernel's time; without them the compiled tick runs in 29 us instead of 44 us (vehicle) and in
15 us instead of 30 us (motor_only), with the same results bit for bit (nothing computed
changes; benchmarks/runner_benchmark.py). What it forbids, each caught: a function that
allocates (``np.empty``) does not compile ("No implementation of function empty"): use
:data:`jit_nrt`; one that returns an array (numba allows only an argument) would hand its
caller a reference it never took, and the caller's release would free the array early:
tests/ev_common/test_jit.py checks that no compiled function of the rig returns an array.
``_nrt`` is numba's own (undocumented) option; numba is pinned in requirements.txt.
"""
import numba as nb

jit = nb.njit(cache=True, error_model='numpy', _nrt=False)

#: With numba's runtime: for the few compiled functions that allocate arrays (a run's work
#: arrays, a neural law's per-period scratch, the tick frames' bit view).
jit_nrt = nb.njit(cache=True, error_model='numpy')

#: For small helpers on the kernel's hottest path: numba inlines them at IR level. Measured: a
#: helper called from every derivative, left out of line, costs the kernel ~20 % of its speed.
jit_inline = nb.njit(cache=True, error_model='numpy', inline='always', _nrt=False)

#: For functions that take switching laws (numba dispatchers) as arguments: numba cannot cache
#: them. A cached index entry keyed by a dispatcher type never matches in a new process (it
#: unpickles to a different dispatcher object), so it always recompiles, and re-saving an index
#: that holds such an entry can fail with "ReferenceError: underlying object has vanished"
#: (seen here). Compiled once per process and law pair instead (~2 s); its callees stay cached.
#: ``nogil``: these are the calls that run a tick (hundreds of microseconds); they touch only
#: their arrays, so they let other threads hold the GIL meanwhile. The MCAP writer's thread
#: then compresses while the kernel runs, instead of waiting for the next release of the GIL
#: (measured: the composed runner 20-25 % faster in wall time on this 2-core machine, the
#: tick-by-tick loop 1.7x; benchmarks/runner_benchmark.py).
jit_law_host = nb.njit(cache=False, error_model='numpy', nogil=True)
