"""The BLAS / OpenMP environment of every worker process (a leaf: imports nothing).

Set before the worker imports numpy: N processes x N threads thrash N cores. The local
pool's and Dask's workers get it (``rollpipe.pipeline.executor``), and so does the fork
server of a make batch (``rollpipe serve``), which sets it before its imports.
"""

from __future__ import annotations

#: one thread for each of the BLAS / OpenMP pools numpy and scipy may use
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
