"""Studies: the sweep engine (``sweep``, ``python -m ev_rig.sweep``: many scenarios on Dask
workers, resumable, one table) and the studies built on it, each a sweep with its own report:
the paper's Table 3 grid (``compare``), the WLTP cycle (``wltp``), the master strategies on
unequal motors (``vmsc``); and the neural controllers' training (``train``). Imports no rclpy.
"""
