"""The ``swarm`` command line (``swarm_cli.main``); nothing imports this package."""

import os

# One BLAS thread per process, set before anything imports NumPy (a user's value wins). Our
# matrices are small (one window, one star graph), and with 4 peers and the sim on 2 cores,
# OpenBLAS's worker threads spin against each other: measured with a 15 s no-loss
# `swarm demo`, the median frame-to-decision latency was 20 ms with OpenBLAS's default
# threads and 11 ms with one.
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
