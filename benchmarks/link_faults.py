"""The load under link faults and strangers, n5 and n10: the issue's cases, measured.

Per mission, each case is one flight over real sockets with signing on (the default):
  normal       lockstep, nobody interfering (the reference figures)
  hijack       lockstep, every attack of tests/attacks.every_attack 3 s in (stranger and
               wrongly signed mode changes and setpoints, forged clocks to the streamer, replays)
  lossy        lockstep, 20 % loss and 200 ms outages at 0.5 Hz on every carrier's incoming link
  stall 3 s    real time, the streamer SIGSTOPped 6 s in, SIGCONT 3 s later
  stall 10 s   the same, 10 s
  kill+restart real time, the streamer SIGKILLed 6 s in, `nonstop-mav stream` started 2 s later
  hold expiry  lockstep, flight.failsafe.hold_s 5, the streamer killed 4 s in: HOLD, the lowered
               formation, LOW
  links 4-11 s real time x2, all radios dead from 4 s to 11 s
  flood        real time, 10 s of setpoints stamped an hour ahead from ever-new source ports
               as a ground station (about 2000 a second per carrier): the process's peak memory
               before and after, and the real-time factor
  flood unsigned  the same with --signing off (the laboratory mode): the peers stay bounded
For each: status, load position / attitude error after the first period (and its ratio to
normal), over the whole flight, slack events, what was refused, the companions' modes.

    python benchmarks/link_faults.py [--missions n5 n10] [--cases normal hijack ...]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from attacks import FlightThread, GroundStation, RecordingRelay, every_attack, udp_ports  # noqa: E402
from harness import free_ports  # noqa: E402

from nonstop_mav.flight.fly import FlyOptions, LinkSpec  # noqa: E402
from nonstop_mav.mavlink.conventions import mavlink2, new_parser  # noqa: E402
from nonstop_mav.mission import load_mission  # noqa: E402
from nonstop_mav.planner.plan import make_plan  # noqa: E402

M = mavlink2
CASES = ["normal", "hijack", "lossy", "stall 3 s", "stall 10 s", "kill+restart", "hold expiry", "links 4-11 s", "flood",
         "flood unsigned"]


def run(plan, mission_file: Path, case: str, work: Path) -> dict:
    n = plan.orbit.n
    T = plan.orbit.period_s
    ports = free_ports(n)
    eps = [f"udpout:127.0.0.1:{p}" for p in ports]
    out = work / case.replace(" ", "_")
    gcs = GroundStation()
    kw = dict(gcs=gcs.url, out=out, progress=False, endpoints=eps)
    relay = None
    lock_d = max(40.0, 2 * T)
    if case in ("normal", "hijack"):
        relay = RecordingRelay(ports[0])
        relay.start()
        opts = FlyOptions(duration_s=lock_d, lockstep=True, streamer_endpoints=[f"udpout:127.0.0.1:{relay.port}"] + eps[1:], **kw)
    elif case == "lossy":
        opts = FlyOptions(duration_s=lock_d, lockstep=True, link=LinkSpec(0.2, 0.2, 0.5, 0.0, 1), **kw)
    elif case.startswith("stall") or case == "kill+restart":
        stall = 10.0 if case == "stall 10 s" else 3.0
        opts = FlyOptions(duration_s=max(6.0 + stall + 12.0, T + 10.0), **kw)
    elif case == "hold expiry":
        d = yaml.safe_load(mission_file.read_text())
        d.setdefault("flight", {})["failsafe"] = {"hold_s": 5}
        mf = work / "hold.yaml"
        mf.write_text(yaml.safe_dump(d))
        plan = make_plan(load_mission(mf))
        from nonstop_mav.flight.team import failsafe_config

        fs = failsafe_config(plan)
        opts = FlyOptions(duration_s=4.0 + 5.5 + fs.descent_m / fs.descent_mps + 10.0, lockstep=True, **kw)
    elif case == "links 4-11 s":
        opts = FlyOptions(duration_s=max(16.0, T + 6.0), speedup=2.0, link_down={i: (4.0, 11.0) for i in range(n)}, **kw)
    elif case.startswith("flood"):
        opts = FlyOptions(duration_s=max(20.0, T + 6.0), signing="off" if case == "flood unsigned" else "mission", **kw)
    else:
        raise SystemExit(f"unknown case {case!r}")
    ft = FlightThread(plan, opts)
    ft.start()
    pid = ft.streamer_pid()
    extra = {}
    if case == "hijack":
        gcs.wait_sim_time(3.0)
        sent = every_attack(gcs, ports, udp_ports(pid), relay)
        extra["sent"] = sent
    elif case.startswith("stall"):
        gcs.wait_sim_time(6.0)
        os.kill(pid, signal.SIGSTOP)
        gcs.pump(10.0 if case == "stall 10 s" else 3.0)
        os.kill(pid, signal.SIGCONT)
    elif case == "kill+restart":
        gcs.wait_sim_time(6.0)
        os.kill(pid, signal.SIGKILL)
        gcs.pump(2.0)
        d = yaml.safe_load(mission_file.read_text())
        d["flight"]["carriers"] = eps
        (work / "restart.yaml").write_text(yaml.safe_dump(d))
        extra["restart"] = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "stream", str(work / "restart.yaml"), "--plan",
                                             str(out / "plan.json"), "--signing", str(out / "team.key"), "--duration", str(opts.duration_s)],
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    elif case == "hold expiry":
        gcs.wait_sim_time(4.0)
        os.kill(pid, signal.SIGKILL)
    elif case.startswith("flood"):
        gcs.wait_sim_time(4.0)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        mav = new_parser(255, 190)  # a ground station: kept as a peer when unsigned traffic is allowed
        t_end = time.time() + 10.0
        k = 0
        s = None
        while time.time() < t_end:
            if k % 500 == 0:
                if s is not None:
                    s.close()
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.bind(("127.0.0.1", 0))
            for i, p in enumerate(ports):
                ms = int(gcs.sim_time_s() * 1000) + 3_600_000 + k
                s.sendto(mav.set_position_target_local_ned_encode(ms, i + 1, 1, M.MAV_FRAME_LOCAL_NED, 0, 500, 500, -100, 0, 18, 0,
                                                                  0, 0, 0, 0, 0).pack(mav), ("127.0.0.1", p))
            k += 1
            if k % 20 == 0:
                gcs.pump(0)
                time.sleep(0.01)
        s.close()
        extra["flood_rounds"] = k
        extra["rss_mb"] = (rss0 / 1024, None)
    while ft.is_alive():
        gcs.pump(0.1)
    summ = ft.result()
    gcs.close()
    if relay is not None:
        relay.close()
    if "restart" in extra:
        o, e = extra["restart"].communicate(timeout=60)
        extra["restart"] = extra["restart"].returncode
    if case.startswith("flood"):
        extra["rss_mb"] = (extra["rss_mb"][0], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    summ["_extra"] = extra
    return summ


def line(case: str, s: dict, normal: dict | None) -> str:
    p, a = s["load_position_error_m"]["max"], s["load_attitude_error_deg"]["max"]
    w = s["whole_flight"]
    r = f" ({p / normal['load_position_error_m']['max']:.2f}x, {a / normal['load_attitude_error_deg']['max']:.2f}x)" if normal else ""
    modes = {}
    for _, (t, m) in s["failsafe"]["events"]:
        modes[m] = modes.get(m, 0) + 1
    x = s["_extra"]
    more = []
    if "sent" in x:
        more.append(f"sent {x['sent']}")
    if "restart" in x:
        more.append(f"restarted streamer exit {x['restart']}")
    if "rss_mb" in x:
        more.append(f"{x['flood_rounds'] * s['carriers']} datagrams; peak memory {x['rss_mb'][0]:.0f} -> {x['rss_mb'][1]:.0f} MB")
    if s["failsafe"]["safe_action"]:
        sa = s["failsafe"]["safe_action"]
        more.append(f"safe action from {sa['start_s']:.2f} s: lowered {sa['lowered_m']:.2f} of {sa['depth_m']:.2f} m, load during it "
                    f"{sa['load_position_error_m_max']:.3f} m / {sa['load_attitude_error_deg_max']:.2f} deg")
    if s["link_losses"]:
        more.append("links lost/regained " + ", ".join(f"{x['carrier']}:{x['lost_at_s']:.2f}/{x['regained_at_s']}" for x in s["link_losses"]))
    ev = [e["event"] for e in s["streamer"]["events"]]
    return (f"{case:>14}: {s['status']:<9} {s['real_time_factor']:.3f}x real time; load {p:.3f} m / {a:.2f} deg{r}; whole flight {w['load_position_error_m']['max']:.3f} m / "
            f"{w['load_attitude_error_deg']['max']:.2f} deg; slack {s['slack_events']}; tension max {s['tension_n']['max']:.1f} N; "
            f"airspeed min {s['airspeed_mps']['min']:.1f} m/s; refused {sum(s['refused'].values())} (streamer "
            f"{sum(s['streamer']['refused'].values())}); companion modes {modes or '-'}; final {sorted(set(s['final_modes']))}"
            + (f"; fly saw {ev}" if ev else "") + ("\n" + " " * 16 + "; ".join(more) if more else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="+", default=["n5", "n10"])
    ap.add_argument("--cases", nargs="+", default=CASES, choices=CASES, metavar="CASE")
    args = ap.parse_args()
    for name in args.missions:
        mf = ROOT / "missions" / f"{name}.yaml"
        plan = make_plan(load_mission(mf))
        print(f"{name}: {plan.orbit.n} carriers, period {plan.orbit.period_s:.2f} s; errors after the first period", flush=True)
        work = Path(tempfile.mkdtemp(prefix=f"link-faults-{name}-"))
        normal = None
        for case in args.cases:
            s = run(plan, mf, case, work)
            if case == "normal":
                normal = s
            print(line(case, s, normal if case != "normal" else None), flush=True)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
