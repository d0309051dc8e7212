"""Test and benchmark harness (not part of the package): flying a single carrier after a
time-parametrised target, reference targets of the designer's character, cable pulls, a
deliberately wrong airframe model, and free UDP ports. Benchmarks import it from tests/ as well.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from nonstop_mav.carriers.autopilot.airframe import AirframeModel, Table1D, ThrustMap, path_axes
from nonstop_mav.carriers.base import Carrier, Setpoint
from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan_file import save_plan


@dataclass(frozen=True)
class TrackingRun:
    """A flown target: per step time_s (n,), hook position error err_ned_m (n, 3) (flown minus
    target), the same split into err_path_m (n, 3) = (along-track, cross-track right, vertical
    down) of the target's velocity, airspeed_mps (n,), modes (n,)."""

    time_s: np.ndarray
    err_ned_m: np.ndarray
    err_path_m: np.ndarray
    airspeed_mps: np.ndarray
    modes: tuple[str, ...]

    def stats(self, t_from_s: float = 0.0, t_to_s: float = np.inf) -> dict:
        """RMS and max of the 3-D error and RMS/max |.| per path axis over [t_from, t_to)."""
        sel = (self.time_s >= t_from_s) & (self.time_s < t_to_s)
        e3 = np.linalg.norm(self.err_ned_m[sel], axis=1)
        ep = self.err_path_m[sel]
        out = {"rms_m": float(np.sqrt(np.mean(e3**2))), "max_m": float(e3.max()),
               "airspeed_min_mps": float(self.airspeed_mps[sel].min()), "airspeed_max_mps": float(self.airspeed_mps[sel].max())}
        for i, name in enumerate(("along", "cross", "vertical")):
            out[f"{name}_rms_m"] = float(np.sqrt(np.mean(ep[:, i] ** 2)))
            out[f"{name}_max_m"] = float(np.abs(ep[:, i]).max())
            out[f"{name}_mean_m"] = float(ep[:, i].mean())
        return out


TargetFn = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
ForceFn = Callable[[float, np.ndarray], np.ndarray]


def fly_target(carrier: Carrier, target: TargetFn, duration_s: float, hook_force: ForceFn | None = None,
               setpoint_period_s: float | None = None, t0_s: float = 0.0, reset: bool = True) -> TrackingRun:
    """Fly `carrier` after a time-parametrised target for duration_s and record the errors.

    target(t) -> (pos_ned_m, vel_ned_mps, acc_ned_mps2) of the hook; hook_force(t, hook_pos_ned_m)
    -> the force on the carrier (N, NED; default none). Setpoints (pos, vel and acc, all three)
    are sent every setpoint_period_s (default: every step). With reset, the carrier starts in
    the target's state at t0_s.
    """
    force = hook_force or (lambda t, p: np.zeros(3))
    if reset:
        p, v, a = target(t0_s)
        carrier.reset(p, v, a, force(t0_s, p), t0_s)
    period = setpoint_period_s or carrier.dt_s
    n = int(round(duration_s / carrier.dt_s))
    ts, err, errp, va, modes = np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), []
    next_sp = carrier.state.time_s
    for k in range(n):
        st = carrier.state
        t = st.time_s
        if t >= next_sp - 1e-9:
            carrier.set_setpoint(Setpoint(t, *target(t)))
            next_sp += period
        st = carrier.step(force(t, st.hook_pos_ned_m))
        p, v, _ = target(st.time_s)
        e = st.hook_pos_ned_m - p
        ax = path_axes(tuple(v), tuple(st.vel_ned_mps))
        ts[k], err[k], va[k] = st.time_s, e, st.airspeed_mps
        errp[k] = (float(np.dot(e, ax[0])), float(np.dot(e, ax[1])), float(np.dot(e, ax[2])))
        modes.append(st.mode)
    return TrackingRun(ts, err, errp, va, tuple(modes))


def circle(radius_m=60.0, speed_mps=16.0, alt_m=100.0):
    """A horizontal circle flown clockwise (seen from above) at constant speed; period."""
    w = speed_mps / radius_m

    def target(t):
        c, s = math.cos(w * t), math.sin(w * t)
        return (np.array([radius_m * c, radius_m * s, -alt_m]), np.array([-speed_mps * s, speed_mps * c, 0.0]),
                np.array([-speed_mps * w * c, -speed_mps * w * s, 0.0]))
    return target, 2.0 * math.pi / w


def inclined_orbit(a_m=56.0, b_m=50.0, inclination_deg=8.0, mean_speed_mps=16.8, speed_swing_mps=2.6, alt_m=100.0):
    """An ellipse in a plane tilted by inclination_deg (climb and descent within +-8 deg), flown
    with a periodic time law that is slowest at the top: speed 15.0 to 20.5 m/s, bank up to 35
    deg, roughly trading speed for height as a good designer's orbit would. A negative
    speed_swing_mps makes it fastest at the top instead, an orbit that must shed energy faster
    than drag allows on the way down. Returns (target, period).
    """
    i = math.radians(inclination_deg)
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, math.cos(i), -math.sin(i)])
    c = np.array([0.0, 0.0, -alt_m])
    om = mean_speed_mps / math.sqrt(a_m * b_m)
    eps = speed_swing_mps / mean_speed_mps

    def target(t):
        tau = om * t
        s, sd, sdd = tau + eps * math.cos(tau), om * (1.0 - eps * math.sin(tau)), -om * om * eps * math.cos(tau)
        p = a_m * math.cos(s) * e1 + b_m * math.sin(s) * e2
        dp = -a_m * math.sin(s) * e1 + b_m * math.cos(s) * e2
        ddp = -a_m * math.cos(s) * e1 - b_m * math.sin(s) * e2
        return c + p, dp * sd, ddp * sd * sd + dp * sdd
    return target, 2.0 * math.pi / om


def pull_towards(point_ned_m, tension_n):
    """A cable of constant tension pulling the hook towards a point (the load below the orbit)."""
    point = np.asarray(point_ned_m, float)

    def force(t, hook_pos_ned_m):
        d = point - hook_pos_ned_m
        return tension_n * d / np.linalg.norm(d)
    return force


def perturbed_airframe(am: AirframeModel) -> AirframeModel:
    """The controller's model off by what a real identification might miss: lift -10 %, drag
    +25 %, pitch stiffness +20 %, control power -20 %, roll damping +20 %, side force -30 %,
    inertia +25 %, thrust -15 %, mass +5 % (for robustness tests)."""
    return dataclasses.replace(
        am, mass_kg=1.05 * am.mass_kg, inertia_kgm2=tuple(1.25 * v for v in am.inertia_kgm2),
        cl_alpha=Table1D(am.cl_alpha.x, tuple(0.9 * v for v in am.cl_alpha.y)),
        cd_alpha=Table1D(am.cd_alpha.x, tuple(1.25 * v for v in am.cd_alpha.y)),
        cm_alpha=Table1D(am.cm_alpha.x, tuple(1.2 * v for v in am.cm_alpha.y)),
        cm_de=0.8 * am.cm_de, croll_da=0.8 * am.croll_da, croll_p=1.2 * am.croll_p, cy_beta=0.7 * am.cy_beta,
        thrust_map=ThrustMap(am.thrust_map.airspeeds_mps, am.thrust_map.throttles,
                             tuple(tuple(0.85 * v for v in row) for row in am.thrust_map.thrust_n)))


PORT_BASE, PORT_BLOCK = 20000, 1000  # pytest-xdist worker gwN hands out ports from [20000 + 1000 N, 21000 + 1000 N)
_port_cursor: list[int] = []


def _worker_ports() -> range | None:
    """Under pytest-xdist, this worker's own block of ports, below the kernel's ephemeral range;
    None elsewhere (or where the block would reach into that range)."""
    w = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not (w.startswith("gw") and w[2:].isdigit()):
        return None
    try:
        ephemeral_lo = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    start = PORT_BASE + int(w[2:]) * PORT_BLOCK
    return range(start, start + PORT_BLOCK) if start + PORT_BLOCK <= ephemeral_lo else None


def _bindable(port: int) -> bool:
    """Whether UDP and TCP both bind 127.0.0.1:port now."""
    for kind in (socket.SOCK_DGRAM, socket.SOCK_STREAM):
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def free_ports(k: int) -> list[int]:
    """k ports on 127.0.0.1 (UDP and TCP) that were free a moment ago (for SITL peers).

    The test binds them only later (a `fly` subprocess seconds later), so under pytest-xdist each
    worker takes them from its own block below the ephemeral range: no other worker's free_ports
    and no socket bound to port 0 (streamers, ground stations, other programs) can be handed the
    same port meanwhile, as two workers drawing from the kernel's ephemeral ports could be.
    Elsewhere: ports the kernel picks."""
    block = _worker_ports()
    if block is None:
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(k)]
        for s in socks:
            s.bind(("127.0.0.1", 0))
        ports = [s.getsockname()[1] for s in socks]
        for s in socks:
            s.close()
        return ports
    if not _port_cursor:
        _port_cursor.append(os.getpid() % len(block))  # another session's worker of the same number starts elsewhere
    ports: list[int] = []
    for _ in range(len(block)):
        p = block[_port_cursor[0]]
        _port_cursor[0] = (_port_cursor[0] + 1) % len(block)
        if _bindable(p):
            ports.append(p)
            if len(ports) == k:
                return ports
    raise RuntimeError(f"fewer than {k} free ports in {block}")


def ideal_mission(path):
    """A mission file read in the laboratory world (`--world ideal`): for the tests whose
    figures are those of perfect sensing, calm or steady air and straight massless lines."""
    return load_mission(path, "ideal")


def ideal_yaml(path) -> dict:
    """A mission file's YAML with `world: ideal` (see ideal_mission)."""
    with open(path) as f:
        return {**yaml.safe_load(f), "world": "ideal"}


def cli_mission(tmp_path):
    """missions/n5.yaml in the laboratory world with its five carriers on free ports, written to
    tmp_path/m.yaml (for a `nonstop-mav fly` subprocess)."""
    d = ideal_yaml(Path(__file__).resolve().parents[1] / "missions" / "n5.yaml")
    d["flight"]["carriers"] = [f"udpout:127.0.0.1:{p}" for p in free_ports(5)]
    mf = Path(tmp_path) / "m.yaml"
    mf.write_text(yaml.safe_dump(d))
    return mf


def plan_file(tmp_path, plan) -> Path:
    """plan written to tmp_path/plan.json, for `fly MISSION --plan` (a flight test that is not
    about planning then does not plan n5 again in its subprocess: 2 CPU seconds)."""
    pf = Path(tmp_path) / "plan.json"
    save_plan(plan, pf)
    return pf
