"""The `nonstop-mav` command line: plan, fly, sweep, stream, keygen.

Exit codes: 0 success (a flyable plan; a flight whose status is ok), 1 the job ran but the
result is not acceptable (a plan not flyable; a flight degraded, or one that could not start),
2 bad input (one line per problem on stderr, no traceback), 3 the load was lost, 130
interrupted (Ctrl-C), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import sys
import warnings
from pathlib import Path

import numpy as np

from . import __version__
from .campaign.sweep import NotFlyable, SweepOptions, replay, sweep
from .carriers.factory import CARRIER_KINDS
from .errors import InputError
from .flight.fly import FlyOptions, LinkSpec, flight_dialect, flight_duration_s, fly
from .flight.host import gcs_target
from .flight.streamer_process import team_streamer
from .flight.team import failsafe_config
from .mavlink.conventions import default_endpoints
from .mavlink.signing import new_key, read_key, write_key
from .mavlink.dialects import DIALECTS
from .mavlink.streamer import StreamerConfig
from .mission import WORLDS, load_mission
from .planner.advice import search_advice
from .planner.plan_file import plan_for, save_plan
from .planner.route import route_margins
from .planner.route_planning import plan_mission
from .planner.report import format_table, summary
from .plots import plot_orbit_3d, plot_profiles, plot_route_3d, plot_route_margins


def json_safe(obj):
    """Replace NaN and infinities (not valid JSON) with null, recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _out_dir(arg: str | None) -> Path | None:
    if arg is None:
        return None
    out = Path(arg)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {arg}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {arg}: cannot create directory ({e.strerror})") from None
    return out


@contextlib.contextmanager
def _taken_back_if_empty(made: Path | None):
    """A folder made for a job goes again if the job fails or is interrupted before writing to it."""
    try:
        yield
    except BaseException:
        if made is not None and made.is_dir() and not any(made.iterdir()):
            made.rmdir()
        raise


def _progress_to_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def cmd_plan(args: argparse.Namespace) -> int:
    signal.signal(signal.SIGTERM, _on_sigterm)  # a batch system's limit: one line, exit 143, no empty --out left
    m = load_mission(args.mission, args.world)
    if args.advise and m.route is not None:  # the search replans the hold alone: its verdict is not the route's
        raise InputError("--advise: searches a mission's hold, not its route (accel_max_mps2, transition_periods_min and "
                         "the legs' speeds are not searched yet): plan the mission without its route to advise its hold")
    made = args.out is not None and not Path(args.out).exists()
    out = _out_dir(args.out)  # before planning: a bad folder fails at once
    with _taken_back_if_empty(out if made else None):
        plan = plan_mission(m, _progress_to_stderr)
        searched = search_advice(plan, _progress_to_stderr) if args.advise and not plan.feasible else None
    written = []
    if out is not None:
        save_plan(plan, out / "plan.json")
        plot_orbit_3d(plan.orbit, out / "orbits_3d.png", f"{m.name}: {plan.method} plan")
        plot_profiles(plan.orbit, m, out / "profiles.png", f"{m.name}: {plan.method} plan, period {plan.orbit.period_s:.1f} s")
        written = ["plan.json", "orbits_3d.png", "profiles.png"]
        if plan.route is not None:
            t = np.arange(0.0, plan.route.duration_s, 0.5)
            plot_route_3d(plan.route, out / "route_3d.png", f"{m.name}: the route, {plan.route.duration_s:.0f} s")
            plot_route_margins(plan.route, route_margins(plan.route, t), t, out / "route_margins.png",
                               f"{m.name}: margins along the route (inside the tracking budget)")
            written += ["route_3d.png", "route_margins.png"]
    if args.json:
        print(json.dumps(json_safe(summary(plan, searched))))
    else:
        print(format_table(plan, searched))
        if written:
            print(f"wrote {', '.join(str(out / w) for w in written)}")
    return 0 if plan.holds_in_air else 1


_TERMINATED = False


def _on_sigterm(signum, frame):
    """SIGTERM ends a flight as Ctrl-C does (summary, logs, the streamer stopped), exit 143: it
    calls whatever handles SIGINT now (the flight loop's, which ends it between two steps)."""
    global _TERMINATED
    _TERMINATED = True
    on_int = signal.getsignal(signal.SIGINT)
    if not callable(on_int):
        raise KeyboardInterrupt
    on_int(signal.SIGINT, frame)


def _check_clock_args(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.speedup) and 0 < args.speedup <= 1000):
        raise InputError(f"--speedup: must be a number in (0, 1000], got {args.speedup:g}")
    if args.duration is not None and not (math.isfinite(args.duration) and 0.1 <= args.duration <= 86400):
        raise InputError(f"--duration: must be a number of seconds in [0.1, 86400], got {args.duration:g}")


def _mission_and_plan(args: argparse.Namespace, m=None):
    """The mission (read now unless given) and its plan: --plan's file, or planned now."""
    m = m if m is not None else load_mission(args.mission, getattr(args, "world", None))
    if args.plan:
        return m, plan_for(args.plan, m, args.mission)
    return m, plan_mission(m, None if getattr(args, "quiet", False) else _progress_to_stderr)


def _link_spec(args: argparse.Namespace) -> LinkSpec:
    for name, v, hi in (("--link-loss", args.link_loss, 1.0), ("--link-burst-ms", args.link_burst_ms, 1e5),
                        ("--link-burst-rate", args.link_burst_rate, 100.0), ("--link-latency-ms", args.link_latency_ms, 1e4)):
        if not (math.isfinite(v) and 0 <= v <= hi) or (name == "--link-loss" and v >= 1):
            raise InputError(f"{name}: must be a number in [0, {hi:g}{')' if name == '--link-loss' else ']'}, got {v:g}")
    rate = args.link_burst_rate if args.link_burst_rate > 0 else (0.5 if args.link_burst_ms > 0 else 0.0)
    return LinkSpec(args.link_loss, args.link_burst_ms / 1000.0, rate, args.link_latency_ms / 1000.0, args.link_seed)


EXIT = {"ok": 0, "lost": 3, "interrupted": 130, "terminated": 143}


def cmd_fly(args: argparse.Namespace) -> int:
    _check_clock_args(args)
    if args.wind_budget is not None and not args.wind_replan:
        raise InputError("--wind-budget: is the wind replan's planning time; it needs --wind-replan")
    if args.wind_budget is None:
        args.wind_budget = FlyOptions.wind_budget_s
    if not (math.isfinite(args.wind_budget) and 1.0 <= args.wind_budget <= 600.0):
        raise InputError(f"--wind-budget: must be a number of seconds in [1, 600], got {args.wind_budget:g}")
    link = _link_spec(args)
    if args.gcs not in (None, "off"):
        gcs_target(args.gcs, "--gcs")  # a bad ground-station string fails before planning
    m = load_mission(args.mission)
    signing = args.signing or m.flight.signing
    if signing not in ("auto", "off"):
        read_key(signing)  # a bad key file fails before anything is written
    opts_check = FlyOptions(carriers=args.carriers, dialect=args.dialect or "mission", load_control=args.load_control or "mission",
                            wind_replan=args.wind_replan)
    flight_dialect(m, opts_check)  # a dialect these carriers or this stream cannot fly fails before anything is written
    out_arg = args.out or str(Path("out") / m.name)
    made = not Path(out_arg).exists()
    out = _out_dir(out_arg)  # before planning: a bad folder fails at once
    signal.signal(signal.SIGTERM, _on_sigterm)  # a batch system's time limit, from planning on
    with _taken_back_if_empty(out if made else None):
        m, plan = _mission_and_plan(args)
    if not plan.feasible:
        sys.stderr.write("nonstop-mav: warning: the plan is not flyable; flying it anyway\n")
    turbulent = m.air.turbulence is not None and m.air.turbulence.model != "none"
    if args.wind_replan and not turbulent and m.air.gust is None:
        sys.stderr.write(f"nonstop-mav: warning: --wind-replan in a world whose wind does not change ({m.world}: "
                         "no gust, no turbulence): nothing will be replanned\n")
    if args.wind_replan and turbulent:
        sys.stderr.write("nonstop-mav: warning: --wind-replan in turbulence: the wind watch takes turbulence for a change of wind "
                         "(measured on n10-wind in light turbulence: it planned for winds that were not there; docs/history-wind-replan.md)\n")
    opts = FlyOptions(duration_s=args.duration, speedup=args.speedup, lockstep=args.lockstep, carriers=args.carriers,
                      frame=args.frame, gcs=("mission" if args.gcs is None else (None if args.gcs == "off" else args.gcs)),
                      out=out, progress=not args.quiet, streamer_log=not args.quiet, signing=args.signing or "mission", link=link,
                      load_control=args.load_control or "mission", dialect=args.dialect or "mission", wind_replan=args.wind_replan,
                      wind_budget_s=args.wind_budget)
    with _taken_back_if_empty(out if made else None):  # a flight refused before it started leaves no folder
        summary = fly(plan, opts)
    if _TERMINATED and summary["status"] != "lost":
        summary["status"] = "terminated"
        summary["status_reasons"] = ["terminated (SIGTERM)" if r == "interrupted" else r for r in summary.get("status_reasons", [])]
    if args.json:
        print(json.dumps(json_safe(summary)))
    else:
        print(format_flight(summary))
    return EXIT.get(summary["status"], 1)


def cmd_sweep(args: argparse.Namespace) -> int:
    """A campaign of lockstep flights (or one run of it again, --replay K)."""
    m = load_mission(args.mission)
    if args.out == "":
        raise InputError("--out: an empty path")
    out = Path(args.out) if args.out is not None else Path("out") / f"sweep-{m.name}"  # made once all is checked
    signal.signal(signal.SIGTERM, _on_sigterm)  # a batch system's time limit: stop, keep what is stored
    try:
        if args.replay is not None:
            r = replay(args.mission, args.spec, out, args.replay)
            if args.json:
                print(json.dumps(json_safe(r)))
            else:
                print(format_replay(r))
            return 1 if r["identical"] is False else EXIT.get(r["row"]["status"], 1)
        opts = SweepOptions(runs=args.runs, out=out, scheduler=args.scheduler, workers=args.workers,
                            keep_files=args.keep_files, progress=not args.quiet, plan=args.plan)
        s = sweep(args.mission, args.spec, opts)
    except NotFlyable as e:
        print(f"nonstop-mav: error: {e}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(json_safe(s)))
    else:
        print(format_sweep(s))
    if s["status"] == "interrupted":
        return 143 if _TERMINATED else 130
    return 3 if s["counts"]["lost"] else (1 if s["counts"]["failed"] or s["counts"]["unflyable"] else 0)


def format_sweep(s: dict) -> str:
    c = s["counts"]
    rate = f", {s['runs_per_hour']:.0f} runs/h" if s["runs_per_hour"] else ""
    counts = ', '.join(f'{v} {k}' for k, v in c.items() if v)
    lines = [f"sweep {s['mission']}: {s['status']}; {s['stored']} of {s['runs']} runs stored"
             f"{f' ({counts})' if counts else ''}; {s['wall_time_s']:.0f} s{rate}"]
    if s["retried"]:
        lines.append(f"  flown more than once (a worker died, or the sweep was stopped mid-run): runs {', '.join(map(str, s['retried']))}")
    if s["failed"]:
        lines.append(f"  failed twice: runs {', '.join(map(str, s['failed']))}")
    if s["status"] == "interrupted":
        lines.append("  interrupted: the same command resumes from what is stored")
    lines.append("  worst runs:")
    for w in s["worst"]:
        pe, ae = w["load_position_error_max_m"], w["load_attitude_error_max_deg"]
        fig = f"{pe:.3f} m / {ae:.2f} deg" if pe is not None and ae is not None else "no figures"
        lines.append(f"    run {w['run']}: {w['status']}, load {fig}; replay: {w['replay']}")
    lines.append(f"  wrote {', '.join(f for f in (s['files']['table'], s['files']['plot']) if f)}")
    return "\n".join(lines)


def format_replay(r: dict) -> str:
    row = r["row"]
    pe, ae = row.get("load_position_error_max_m"), row.get("load_attitude_error_max_deg")
    fig = f"load {pe:.3f} m / {ae:.2f} deg" if pe is not None and ae is not None else "no figures"
    same = ("no stored row to compare" if r["identical"] is None else
            "figures identical to the stored row" if r["identical"] else
            "DIFFERS from the stored row: " + "; ".join(f"{k} {a} -> {b}" for k, (a, b) in r["differences"].items()))
    return f"replay of run {r['run']}: {row['status']}, {fig}; {same}\n  wrote {r['files']}"


def cmd_stream(args: argparse.Namespace) -> int:
    """Stream a plan to running vehicles (a real team, or a flight's simulated carriers)."""
    _check_clock_args(args)
    if not (math.isfinite(args.wait) and 1.0 <= args.wait <= 3600.0):
        raise InputError(f"--wait: must be a number of seconds in [1, 3600], got {args.wait:g}")
    m = load_mission(args.mission, args.world)
    choice = args.signing or m.flight.signing  # the key before planning
    if choice == "auto":
        raise InputError("--signing: a streamer joins a team: give the team's key file (or 'off')")
    key = None if choice == "off" else read_key(choice)
    signal.signal(signal.SIGTERM, _on_sigterm)
    m, plan = _mission_and_plan(args, m)
    endpoints = list(m.flight.carriers or default_endpoints(m.n))
    failsafe = failsafe_config(plan)
    cfg = StreamerConfig(endpoints=endpoints, rate_hz=m.flight.setpoint_rate_hz, frame=args.frame, lockstep=args.lockstep,
                         speedup=args.speedup, duration_s=flight_duration_s(plan, args.duration), key=key,
                         hold_after_loss_s=failsafe.takeover_s + failsafe.hold_s, dialect=args.dialect or m.flight.dialect,
                         connect_timeout_s=args.wait)
    try:
        rep = team_streamer(plan, cfg, failsafe).run()
    except ValueError as e:
        raise InputError(f"flight.carriers: {e}") from None
    if rep.status != "ok":
        print(f"nonstop-mav: error: {rep.status}", file=sys.stderr)
    print(json.dumps(json_safe(rep.__dict__)))
    return 0 if rep.status == "ok" else 1


def cmd_keygen(args: argparse.Namespace) -> int:
    passphrase, _ = new_key()
    write_key(args.path, passphrase)
    print(f"wrote a team key to {args.path} (owner-only); give it to every member: flight.signing: {args.path}; "
          "a ground station takes its passphrase (MAVProxy: signing key PASSPHRASE)")
    return 0


def format_flight(s: dict) -> str:
    if "sim_time_s" not in s:  # nothing flew
        return f"flight {s['mission']}: {s['status']}; {s['carriers']} carriers; wrote {', '.join(s['files'].values())}"
    p, a = s["load_position_error_m"], s["load_attitude_error_deg"]
    after = ("after the first period" if s["figures_from_s"] > 0 else
             "over the whole flight (shorter than one period: the settling is in)")
    lines = [
        f"flight {s['mission']}: {s['status']}; {s['carriers']} {s['carrier_model']} carriers, {s['clock']}, signing {s['signing']}",
        *(f"  {r}" for r in s["status_reasons"]),
        f"  {s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.1f} s ({s['real_time_factor']:.1f}x real time)",
        f"  load position error {after}: max {p['max']:.3f} m, rms {p['rms']:.3f} m",
        f"  load attitude error {after}: max {a['max']:.2f} deg, rms {a['rms']:.2f} deg",
        f"  airspeed {s['airspeed_mps']['min']:.2f} - {s['airspeed_mps']['max']:.2f} m/s, bank max {s['bank_deg_max']:.1f} deg, "
        f"tension {s['tension_n']['min']:.2f} - {s['tension_n']['max']:.2f} N, slack events {s['slack_events']}",
        f"  setpoints received {s['setpoints_received']}, rate {s['setpoint_rate_hz']['min']:.2f} - {s['setpoint_rate_hz']['max']:.2f} Hz"
        f" (requested {s['setpoint_rate_hz']['requested']:g})",
        f"  link losses {len(s['link_losses'])}; refused {sum(s['refused'].values())} packets; final modes {', '.join(s['final_modes'])}",
        *_promise_lines(s.get("plan_check")),
        *_air_lines(s.get("air")),
        *_route_flown_lines(s.get("route")),
        *_load_control_lines(s.get("load_control")),
        f"  wrote {', '.join(s['files'].values())}",
    ]
    return "\n".join(lines)


def _load_control_lines(lc: dict | None) -> list[str]:
    """The load controller, when it flew: what it measured and moved, and its fades and holds."""
    if lc is None:
        return []
    ev = [e["event"] for e in lc.get("events", [])]
    fades = sum(1 for e in ev if e.startswith("no load measurements"))
    limit = "no limit" if lc["limit_m"] is None else f"{lc['limit_m']:g} m"
    return [f"  load controller on: {lc['measurements']} measurements, largest move {lc['move_max_m']:.3f} m along a cable "
            f"(limit {limit}), learning held {lc['learning_held_s']:.1f} s, {fades} fades without measurements"]


def _route_flown_lines(rt: dict | None) -> list[str]:
    """A route's flight in one line: how far the load was carried, and whether the route was flown to its end."""
    if rt is None:
        return []
    end = "to its end" if rt["flown_to_s"] >= rt["planned_duration_s"] else (
        f"CUT SHORT at {rt['flown_to_s']:.1f} s of its {rt['planned_duration_s']:.1f} s")
    return [f"  route flown {end}: the load carried {rt['carried_m']:.1f} m of the route's {rt['route_length_m']:.1f} m"]


def _air_lines(air: dict | None) -> list[str]:
    """The load's errors as the plan predicted them in the mission's air, beside the flown ones."""
    if air is None:
        return []
    pr, fl = air["predicted"], air["flown"]
    return [f"  the plan predicted in this air (sigma_u {pr['sigma_u_mps']:.2f} m/s): {pr['attitude_rms_deg']:.2f} deg and "
            f"{pr['position_rms_m']:.3f} m RMS, {pr['attitude_max_deg']:.1f} deg and {pr['position_max_m']:.2f} m at worst; flown "
            f"{fl['attitude_rms_deg']:.2f} deg and {fl['position_rms_m']:.3f} m RMS, {fl['attitude_max_deg']:.1f} deg and "
            f"{fl['position_max_m']:.2f} m at worst"]


def _promise_lines(pc: dict | None) -> list[str]:
    """The flight against its plan's promise, in one line: kept or broken, and the carriers'
    tracking beside the budget."""
    if pc is None:
        return []
    t, b = pc["tracking"], pc["budget"]
    track = (f"tracking {t['along_cable_m']:.3f}/{b['along_cable_m']:g} m along, {t['across_cable_m']:.3f}/{b['across_cable_m']:g} m "
             f"across, {t['airspeed_mps']:.2f}/{b['airspeed_mps']:g} m/s, +{t['bank_deg']:.1f}/{b['bank_deg']:g} deg bank")
    if pc["kept"] is None:
        return [f"  no promise to keep: the plan is not flyable; {track} (flown/budget)"]
    if pc["kept"] and not pc["carriers_inside_budget"]:
        # the promise holds for carriers inside the budget: no limit broke, but they were not inside it
        return [f"  plan's promise kept, though the carriers flew outside the budget it covers; {track} (flown/budget)"]
    return [f"  plan's promise {'kept' if pc['kept'] else 'BROKEN'}; {track} (flown/budget)"]


def _clock_args(p: argparse.ArgumentParser, verb: str, duration: str, speedup: str, lockstep: str) -> None:
    """--plan, --duration, --speedup, --lockstep, shared by fly and stream."""
    p.add_argument("--plan", metavar="FILE", help=f"{verb} this plan file instead of planning")
    p.add_argument("--duration", type=float, metavar="S", help=duration)
    p.add_argument("--speedup", type=float, default=1.0, metavar="X", help=speedup)
    p.add_argument("--lockstep", action="store_true", help=lockstep)
    p.add_argument("--world", choices=WORLDS, help="the simulated world: realistic (sensors and estimator, model error, turbulence, lines with weight and drag) or ideal (the laboratory world, for comparison); default: the mission's world key, realistic")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="nonstop-mav", description="Cooperative fixed-wing carriers holding a cable-suspended load still.")
    ap.add_argument("--version", action="version", version=f"nonstop-mav {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("plan", help="design the carrier orbits of a mission and check them")
    p.add_argument("mission", help="mission file (YAML)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--out", metavar="DIR", help="write plan.json and PNG plots into DIR")
    p.add_argument("--advise", action="store_true",
                   help="for a refused plan, search for the nearest change of the mission that makes it flyable (tens of plans; progress on stderr)")
    p.add_argument("--world", choices=WORLDS, help="the simulated world: realistic (sensors and estimator, model error, turbulence, lines with weight and drag) or ideal (the laboratory world, for comparison); default: the mission's world key, realistic")
    p.set_defaults(func=cmd_plan)
    f = sub.add_parser("fly", help="plan (or load a plan) and fly it in simulation over MAVLink")
    f.add_argument("mission", help="mission file (YAML)")
    _clock_args(f, "fly", "simulated seconds (default: flight.duration_s)", "wall-clock speed (1 = real time, the default)",
                "as fast as possible, deterministic")
    f.add_argument("--carriers", choices=CARRIER_KINDS, default="jsbsim",
                   help="JSBSim aircraft (default), the paper's ideal point masses, or kinematic perfect trackers")
    f.add_argument("--frame", choices=("local", "global"), default="local", help="SET_POSITION_TARGET_LOCAL_NED (default) or _GLOBAL_INT")
    f.add_argument("--dialect", choices=DIALECTS, help="the flight stack the carriers speak and fly: generic (nonstop-mav's own vehicle), px4 (fixed-wing OFFBOARD) or ardupilot (ArduPlane GUIDED); default: flight.dialect, generic")
    f.add_argument("--gcs", metavar="CONN", help="ground-station link (default: flight.gcs, udpout:127.0.0.1:14550); 'off' for none")
    f.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    f.add_argument("--out", metavar="DIR", help="where the CSV log, .tlog and plots go (default out/MISSION)")
    f.add_argument("--quiet", action="store_true", help="no progress lines, nor the streamer's event lines (warnings and errors still print)")
    f.add_argument("--load-control", choices=("on", "off"),
                   help="the team corrects its orbits from the load's measured pose, over the load's own link (default: the mission's load_control; off where it names none)")
    f.add_argument("--wind-replan", action="store_true",
                   help="the streamer estimates the wind from the carriers' telemetry and, when it drifts beyond what the plan tolerates, "
                        "moves the team to a plan for the new wind in flight (control/wind.py)")
    f.add_argument("--wind-budget", type=float, default=None, metavar="S",
                   help="--wind-replan: the flight time a new plan has from its decision to its transition (default 8 s; "
                        "the realistic world's planner, lines in the loop, needs more)")
    f.add_argument("--signing", metavar="KEY", help="the team's key file, 'auto' (a new key for the flight) or 'off' (default: flight.signing)")
    f.add_argument("--link-loss", type=float, default=0.0, metavar="P", help="drop this share of each carrier's incoming packets")
    f.add_argument("--link-burst-ms", type=float, default=0.0, metavar="MS", help="outages of this length on each carrier's link")
    f.add_argument("--link-burst-rate", type=float, default=0.0, metavar="HZ", help="how often the outages come (default 0.5 Hz)")
    f.add_argument("--link-latency-ms", type=float, default=0.0, metavar="MS", help="delay what gets through")
    f.add_argument("--link-seed", type=int, default=0, metavar="N", help="seed of the degraded links")
    f.set_defaults(func=cmd_fly)
    st = sub.add_parser("stream", help="stream a plan to running vehicles (flight.carriers) over MAVLink")
    st.add_argument("mission", help="mission file (YAML)")
    _clock_args(st, "stream", "phase-clock seconds to stream (default: flight.duration_s)", "the vehicles' clock speed (wall-clock mode)",
                "the vehicles run in lockstep")
    st.add_argument("--frame", choices=("local", "global"), default="local")
    st.add_argument("--dialect", choices=DIALECTS, help="the vehicles' flight stack: generic, px4 (OFFBOARD) or ardupilot (GUIDED); default: flight.dialect, generic")
    st.add_argument("--signing", metavar="KEY", help="the team's key file or 'off' (default: flight.signing)")
    st.add_argument("--wait", type=float, default=30.0, metavar="S",
                    help="how long to wait for every vehicle's heartbeat, and then for each to take the mode (default 30 s)")
    st.set_defaults(func=cmd_stream)
    sw = sub.add_parser("sweep", help="a campaign: one plan flown in many drawn worlds, on Dask (resumable)")
    sw.add_argument("mission", help="mission file (YAML)")
    sw.add_argument("--spec", metavar="FILE", help="sweep file: seed, periods, factors (default: the built-in campaign)")
    sw.add_argument("--runs", type=int, default=40, metavar="N", help="how many runs (default 40)")
    sw.add_argument("--plan", metavar="FILE", help="fly this plan of the mission (plan.json) instead of planning it (a store flies its own)")
    sw.add_argument("--out", metavar="DIR", help="the campaign's store (default out/sweep-MISSION); rerun to resume")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, metavar="N", help="local cluster: worker processes (default: one per core)")
    sw.add_argument("--keep-files", action="store_true", help="keep every run's CSV, .tlog and plot")
    sw.add_argument("--replay", type=int, metavar="K", help="fly run K of the stored campaign again, alone, and compare")
    sw.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    sw.add_argument("--quiet", action="store_true", help="no header, cluster or progress lines (warnings and errors still print)")
    sw.set_defaults(func=cmd_sweep)
    k = sub.add_parser("keygen", help="create a team's MAVLink 2 signing key file")
    k.add_argument("path", help="where to write the key (refuses to overwrite)")
    k.set_defaults(func=cmd_keygen)
    return ap


_TRACKER_QUIET = "ignore::UserWarning:multiprocessing.resource_tracker"


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # argparse already printed its one-line usage error
        return 2 if e.code not in (0, None) else 0
    if args.command is None:
        ap.print_help()
        return 2
    warnings.simplefilter("ignore")  # findings reach the user through the reports, not as warnings
    # and the resource tracker (a process multiprocessing starts with these flags) cleans up
    # after a sweep's workers stopped by a signal without two lines about leaked semaphores
    if _TRACKER_QUIET not in sys.warnoptions:
        sys.warnoptions.append(_TRACKER_QUIET)
    try:
        return args.func(args)
    except InputError as e:
        for line in e.lines:
            print(f"nonstop-mav: error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nonstop-mav: {'terminated' if _TERMINATED else 'interrupted'}", file=sys.stderr)
        return 143 if _TERMINATED else 130


if __name__ == "__main__":
    sys.exit(main())
