"""Imported once by the local pool's fork server, so that every job forked from it starts
with numpy, scipy, cvxpy and the pipeline already loaded (a fresh interpreter spends seconds
importing them). One BLAS/OpenMP thread per job: the pool runs one job per core, and a fork
server should hold no threads."""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import cvxpy  # noqa: E402,F401
import numpy  # noqa: E402,F401
import scipy.ndimage  # noqa: E402,F401
import scipy.spatial  # noqa: E402,F401

# ... and every module a job imports on its way (measured: a rig and an export), so that no
# module is compiled under the job's memory cap (a parser out of memory can raise
# SyntaxError rather than MemoryError; with PYTHONDONTWRITEBYTECODE nothing is cached)
from .. import (  # noqa: E402,F401
    cli,
    export,
    exportset,
    qp,
    rig,
    rigfile,
    rigidity,
    rigschema,
    solver,
    subdivide,
    svg,
)
from ..solver import helper  # noqa: E402,F401
from . import child, job, stamp  # noqa: E402,F401
