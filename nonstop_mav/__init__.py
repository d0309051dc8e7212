"""nonstop-mav: cooperative fixed-wing UAV teams holding a cable-suspended load still.

Layers, lowest first (each imports only from those before it):
  physics   constants, rotations, WGS-84 geodesy, the cable law
  paper     the paper's admissible-force geometry, periodic series, Problem 1, linear solution
  carriers  the Carrier interface, ideal carriers, aircraft model files, JSBSim, autopilots
  mavlink   MAVLink conventions, the vehicle bridge, the setpoint streamer, .tlog
  mission   mission files
  planner   kinematics, constraints, stiffness, the designer, plans and plan files
  sim       the rigid load and cables, fleets, the one simulation loop, logs and metrics
  plots     PNG figures of plans and flights
  control   the team's load controller (closed-loop load holding)
  flight    the MAVLink-hosted fleet and `nonstop-mav fly`
  cli       the command line

Importing the package pins the BLAS and OpenMP thread pools of numpy and scipy to one thread:
the planner's small matrices run faster single-threaded, and a plan must come out bit for bit
the same whatever thread count the machine's BLAS would otherwise pick.

On x86-64 it also pins, when numpy is not yet imported, the kernels numpy and OpenBLAS pick for
the CPU to the AVX2/FMA level (x86-64-v3), so that a plan is the same on machines with and
without AVX-512: those kernels round sums and sin/cos in other last bits, and the designer's
SLSQP multi-start can amplify last bits into another local optimum. (With the same code and
packages, n5-route's first ramp had 0.132 of margin where docs/history-routes.md's figures were measured and
0.020 on an AVX2-only machine; the CPU's kernels are the one input we know of that differs.)
Set the two variables yourself to opt out. A process that imported numpy first keeps the
kernels numpy picked: importing the package then warns (RuntimeWarning) when those are the
AVX-512 ones, since that process's plans may differ in their last bits from `nonstop-mav plan`'s.
"""

import os as _os
import platform as _platform
import sys as _sys

_X86 = _platform.machine().lower() in ("x86_64", "amd64")
_NUMPY_FIRST = "numpy" in _sys.modules and "NPY_DISABLE_CPU_FEATURES" not in _os.environ
if _X86 and "numpy" not in _sys.modules:
    _os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR")
    _os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import warnings as _warnings  # noqa: E402

import numpy  # noqa: E402 - after the kernel pin above
import scipy.linalg  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

__version__ = "0.1.0"

threadpool_limits(limits=1)


try:
    from numpy._core._multiarray_umath import __cpu_features__ as _CPU_FEATURES  # noqa: E402 - numpy 2
except ImportError:  # numpy 1.x
    from numpy.core._multiarray_umath import __cpu_features__ as _CPU_FEATURES  # noqa: E402


def avx512_kernels_in_use() -> bool:
    """Whether numpy dispatches to its AVX-512 (x86-64-v4) kernels in this process: the kernels
    the pin above turns off, which a process that imported numpy first keeps."""
    return any(_CPU_FEATURES.get(k, False) for k in ("X86_V4", "AVX512_SKX", "AVX512_ICL", "AVX512_SPR"))


if _X86 and _NUMPY_FIRST and avx512_kernels_in_use():
    _warnings.warn("numpy was imported before nonstop_mav and uses its AVX-512 kernels: plans made in this process may "
                   "differ in their last bits from `nonstop-mav plan`'s and from those of machines without AVX-512; "
                   "import nonstop_mav first (or set NPY_DISABLE_CPU_FEATURES yourself to opt out)", RuntimeWarning, stacklevel=2)
del numpy, scipy, threadpool_limits, _os, _platform, _sys, _warnings, _X86, _NUMPY_FIRST
