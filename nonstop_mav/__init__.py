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
"""

import numpy
import scipy.linalg
from threadpoolctl import threadpool_limits

__version__ = "0.1.0"

threadpool_limits(limits=1)
del numpy, scipy, threadpool_limits
