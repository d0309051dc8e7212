"""How fast `nonstop-mav fly --lockstep` runs, and what bounds it, measured in one run.

Prints first the floor of a carrier's tick: what JSBSim behind Python and a real MAVLink link
(pymavlink, UDP) cost before any autopilot, estimator, sensor or load does anything, against the
issue's target of 3x bare JSBSim per carrier. Then, per mission, the load-and-lines step compiled
against its numpy reference, and for missions/n5.yaml and missions/n10.yaml the lockstep real-time factor (simulated
seconds per wall second) over several repetitions (median and best: this machine's speed
varies from run to run), the ratio of that to bare JSBSim stepping measured here in the same
run, and where the time of one step goes (carriers' autopilots, JSBSim, the load integrator,
the MAVLink bridges, the rest). Then a wall-clock flight at real time: the setpoint rate and
the phase skew between carriers, measured at the carriers.

    python benchmarks/fly_speed.py [--repeats 3] [--seconds 40]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
import time
from pathlib import Path

import nonstop_mav  # noqa: F401 - before numpy: the package pins numpy's CPU kernels only if it comes first
import numpy as np  # noqa: E402

from nonstop_mav.carriers.autopilot.fixed_wing import FixedWingAutopilot
from nonstop_mav.carriers.base import CarrierState
from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.flight.team import team_load_sim
from nonstop_mav.mavlink.bridge import VehicleBridge
from nonstop_mav.mavlink.conventions import new_parser, parse_datagram
from nonstop_mav.mavlink.signing import key_of, pack_next, sign_outgoing
from nonstop_mav.mission import load_mission
from nonstop_mav.physics.geodesy import GeodeticOrigin
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.sim.load import LoadSim
from nonstop_mav.sim.loop import planned_start

ROOT = Path(__file__).resolve().parents[1]


def bare_aircraft() -> JSBSimAircraft:
    """One X8 at 120 Hz in level flight at 18 m/s, 100 m up, no autopilot, turbulence or load."""
    ac = JSBSimAircraft("skywalker_x8", GeodeticOrigin(47.3977, 8.5456, 488.0), None, 1.0 / 120.0)
    ac.set_state((0.0, 0.0, -100.0), (18.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ac.set_controls(0.0, 0.0, 0.0, 0.67)
    return ac


def bare_jsbsim_rtf(seconds: float = 20.0) -> float:
    """Real-time factor of one bare JSBSim X8 stepped at 120 Hz (no autopilot)."""
    ac = bare_aircraft()
    n = int(seconds * 120)
    t0 = time.perf_counter()
    for _ in range(n):
        ac.step()
    return seconds / (time.perf_counter() - t0)


def floor_per_carrier_tick(n: int = 20000) -> dict[str, float]:
    """What one carrier's 1/60 s lockstep tick cannot cost less than with JSBSim behind Python
    and a real MAVLink link, in microseconds, measured here: the two 120 Hz JSBSim steps alone
    (the bare figure the target is a multiple of), reading the aircraft's state once and writing
    its controls and hook force once (the Python binding's property calls), and the two
    datagrams every carrier must pass each tick in lockstep (its setpoint in, its position out),
    each packed and signed by pymavlink, sent and received over 127.0.0.1 UDP, and parsed."""
    ac = bare_aircraft()

    def per_call(f, k=n):
        t0 = time.perf_counter()
        for _ in range(k):
            f()
        return 1e6 * (time.perf_counter() - t0) / k

    run = ac.fdm.run
    out = {"JSBSim step (fdm.run, C++)": 2 * per_call(run)}
    out["state read (37 properties)"] = per_call(ac.read)
    f = np.array([0.0, 0.0, 10.0])

    def write():
        ac.set_controls(0.01, -0.02, 0.0, 0.6)
        ac.set_hook_force_ned_n(f)

    out["controls and hook force written"] = per_call(write)
    tx, rx = new_parser(250, 190), new_parser(1, 1)
    sign_outgoing(tx, key_of("floor"), 0)
    a, b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM), socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b.bind(("127.0.0.1", 0))
    a.connect(b.getsockname())
    msg = tx.set_position_target_local_ned_encode(1000, 1, 1, 1, 0, 10.0, 20.0, -40.0, 15.0, 1.0, 0.0, 0.1, 0.2, 0.0, 0.0, 0.0)

    def datagram():
        a.send(pack_next(tx, msg))
        parse_datagram(rx, b.recv(512))

    out["2 datagrams (pack, sign, send, receive, parse)"] = 2 * per_call(datagram, n // 4)
    wire = pack_next(tx, msg)

    def syscalls():
        a.send(wire)
        b.recv(512)

    out["  of which the sockets alone (send, receive)"] = 2 * per_call(syscalls, n // 4)
    a.close()
    b.close()
    return out


def load_step_us(plan, m, compiled: bool, seconds: float = 5.0) -> float:
    """Microseconds per 1/60 s step of the mission's load and lines (the realistic world's
    lumped-mass chains), the hooks flying the planned orbit: sim.kernels or the numpy reference."""
    orbit = plan.orbit
    dt = 1.0 / 60.0
    sim = team_load_sim(m, orbit, dt)
    if not compiled:
        sim = LoadSim(sim.load, sim.b, sim.cables, dt, sim.wind, lines=sim.lines, load_air=sim.load_air, compiled=False)
    k = int(seconds / dt)
    pos, vel, _ = orbit.targets(dt * np.arange(k + 1))

    def states(j):
        return [CarrierState(j * dt, pos[j, i], vel[j, i], vel[j, i], 18.0) for i in range(orbit.n)]

    start = planned_start(orbit)
    sim.start(start.load, 0.0, states(0), hook_acc_ned_mps2=start.hook_acc_ned_mps2)
    sim.advance(states(1))  # the compiled kernel's first call loads it from numba's cache
    todo = [states(j) for j in range(2, k + 1)]
    t0 = time.perf_counter()
    for st in todo:
        sim.advance(st)
    return 1e6 * (time.perf_counter() - t0) / len(todo)


def timed_flight(plan, seconds: float, out: Path):
    """One lockstep flight with timers around the parts of a step."""
    acc: dict[str, float] = {}
    originals = []

    def wrap(cls, name, key):
        f = getattr(cls, name)
        originals.append((cls, name, f))

        def g(*a, **k):
            t = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - t
        setattr(cls, name, g)

    wrap(FixedWingAutopilot, "update", "autopilots")
    wrap(JSBSimAircraft, "step", "JSBSim")
    wrap(LoadSim, "advance", "load integrator")
    wrap(VehicleBridge, "poll", "MAVLink bridges")
    wrap(VehicleBridge, "publish", "MAVLink bridges")
    wrap(VehicleBridge, "apply_due", "MAVLink bridges")
    try:
        s = fly(plan, FlyOptions(duration_s=seconds, lockstep=True, gcs=None, out=out, progress=False), log=lambda x: None)
    finally:
        for cls, name, f in originals:
            setattr(cls, name, f)
    return s, acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=40.0)
    args = ap.parse_args()
    bare = bare_jsbsim_rtf()
    print(f"bare JSBSim X8 at 120 Hz: {bare:.0f}x real time")
    floor = floor_per_carrier_tick()
    jsb = floor["JSBSim step (fdm.run, C++)"]
    print(f"\nthe floor of one carrier's 1/60 s lockstep tick, us (target: 3x bare JSBSim = {3 * jsb:.1f} us):")
    for k, v in floor.items():
        print(f"    {k:52s} {v:7.1f}")
    least = sum(v for k, v in floor.items() if not k.startswith("  "))
    print(f"    {'sum: before any autopilot, estimator, sensor or load':52s} {least:7.1f}  = {least / jsb:.1f}x bare JSBSim")
    with tempfile.TemporaryDirectory() as tmp:
        for name, target in (("n5", 10.0), ("n10", 5.0)):
            plan = make_plan(load_mission(ROOT / "missions" / f"{name}.yaml"))
            rtfs, statuses = [], set()
            for k in range(args.repeats):
                s = fly(plan, FlyOptions(duration_s=args.seconds, lockstep=True, gcs=None, out=Path(tmp) / name, progress=False),
                        log=lambda x: None)
                # a lost load is a figure of the world, not of the speed: the flight goes on to its end
                assert s["sim_time_s"] >= args.seconds - 0.1, (s["status"], s["sim_time_s"])
                rtfs.append(s["real_time_factor"])
                statuses.add(s["status"])
            med = statistics.median(rtfs)
            m = load_mission(ROOT / "missions" / f"{name}.yaml")
            fast, ref = load_step_us(plan, m, True), load_step_us(plan, m, False)
            print(f"\n{name}: the load and its lumped-mass lines, per 1/60 s step: {fast:.0f} us compiled (sim.kernels), "
                  f"{ref:.0f} us by the numpy reference: {ref / fast:.1f}x")
            print(f"{name}: lockstep {med:.1f}x real time (median of {args.repeats}; best {max(rtfs):.1f}, worst {min(rtfs):.1f}; "
                  f"target {target:g}x) = {med / bare:.4f} of bare JSBSim, {med * plan.orbit.n / bare:.3f} per carrier "
                  f"(target 0.33): {1e6 / (60.0 * med * plan.orbit.n):.0f} us per carrier per tick; the load: {', '.join(sorted(statuses))}")
            s, acc = timed_flight(plan, args.seconds, Path(tmp) / f"{name}-timed")
            wall = s["wall_time_s"]
            steps = s["sim_time_s"] * 60.0
            autopilot = acc.get("autopilots", 0.0)
            parts = {"carriers' autopilots": autopilot, "JSBSim": acc.get("JSBSim", 0.0),
                     "load integrator": acc.get("load integrator", 0.0), "MAVLink bridges": acc.get("MAVLink bridges", 0.0)}
            # advance_load is outside the carriers; the carriers' other glue is in "the rest".
            rest = wall - sum(parts.values())
            print(f"  where a step goes ({steps / wall:.0f} steps/s at 60 Hz control, the instrumented run is slower):")
            for k, v in list(parts.items()) + [("the rest (carrier glue, loop, logging, waits)", rest)]:
                print(f"    {k:48s} {1e6 * v / steps:7.1f} us  {100 * v / wall:5.1f} %")
        plan = make_plan(load_mission(ROOT / "missions" / "n5.yaml"))
        s = fly(plan, FlyOptions(duration_s=20.0, speedup=1.0, gcs=None, out=Path(tmp) / "wall", progress=False), log=lambda x: None)
        r = s["setpoint_rate_hz"]
        print(f"\nn5 at real time, 20 s: setpoint rate measured at the carriers {r['min']:.2f} to {r['max']:.2f} Hz "
              f"(requested {r['requested']:g}); phase skew between carriers max {s['phase_skew_ms']['max']:.2f} ms, "
              f"99th percentile {s['phase_skew_ms']['p99']:.2f} ms; longest gap between setpoint stamps "
              f"{max(s['setpoint_gap_ms_max'])} ms; real-time factor {s['real_time_factor']:.3f}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
