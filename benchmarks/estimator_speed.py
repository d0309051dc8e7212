"""What sensing and estimation cost a carrier per control step: the sensor models, the onboard
filter, the controller's measurement and the reported estimate, averaged over 3000 steps of one
X8 on a circle (RTK suite). A figure of this machine, not an assertion (it was 86 us on an idle
one of these 2-core machines).

    python benchmarks/estimator_speed.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from harness import circle  # noqa: E402

from nonstop_mav.carriers.base import Setpoint  # noqa: E402
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier  # noqa: E402
from nonstop_mav.carriers.sensing import SensorConfig  # noqa: E402

DT = 1.0 / 60.0


def main() -> None:
    car = JSBSimCarrier(dt_s=DT, fdm_steps=2, wind_ned_mps=(0.0, 3.0, 0.0), sensors=SensorConfig.rtk(), seed=9)
    target, _ = circle()
    car.reset(*target(0.0), np.zeros(3), 0.0)
    for _ in range(60):
        car.set_setpoint(Setpoint(car.state.time_s, *target(car.state.time_s)))
        car.step(np.zeros(3))
    tr = car._truth()
    n = 3000
    t0 = time.perf_counter()
    for k in range(n):
        car.nav.step(car._suite.sample(tr._replace(time_s=tr.time_s + (k + 1) * DT)))
        car._nav_measurement()
        car.nav.estimate()
    print(f"sensing + estimation: {(time.perf_counter() - t0) / n * 1e6:.1f} us per control step")


if __name__ == "__main__":
    main()
