# Dask settings for the workers that run the rig's sweeps. The local cluster of
# `python -m ev_rig.sweep` applies them (ev_rig.studies.sweep.worker_config); for workers you start
# yourself, point Dask at this folder: DASK_CONFIG=ros2_ws/config/dask dask worker ...
distributed:
  worker:
    profile:
      # the statistical profiler samples the running task's stack every 10 ms for the
      # dashboard: each time it takes the GIL from the run (runs 15-20 % slower)
      enabled: false
  nanny:
    pre-spawn-environ:
      # the nanny sets it to 64 KiB so that freed memory goes back to the system at once; it
      # also fixes glibc's mmap threshold at 128 KiB, so every larger array a run allocates
      # and frees is mapped, faulted in and unmapped again (runs 19 % slower). null: unset,
      # glibc's defaults, as in a serial run
      MALLOC_TRIM_THRESHOLD_: null
