"""The one compilation setting of the rig's kernels.

``error_model='numpy'``: a float division by zero gives inf/nan (caught by the plant's finiteness
check after each tick) instead of a per-division Python-style check that costs branches on
every operation of the hot loop. ``cache=True`` with one NUMBA_CACHE_DIR per run (scripts/env.sh)
lets every process reuse one compilation. No fastmath: results stay IEEE and bit-reproducible.
"""
import numba as nb

jit = nb.njit(cache=True, error_model='numpy')

#: For small helpers on the kernel's hottest path: numba inlines them at IR level. Measured: a
#: helper called from every derivative, left out of line, costs the kernel ~20 % of its speed.
jit_inline = nb.njit(cache=True, error_model='numpy', inline='always')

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
