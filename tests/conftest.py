"""Test-session settings. The suite runs on two pytest-xdist workers (pyproject's addopts);
each pins BLAS to one thread, since the package's matrices are small (4-24 states) and two
workers each spawning BLAS threads on two cores only oversubscribe them."""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
