"""The wind watch: the streamer's estimate of the wind from the carriers' telemetry, and the move to
a new plan when the wind drifts beyond what the plan flown tolerates.

Estimate. Every carrier reports its velocity over ground v (LOCAL_POSITION_NED) and its airspeed
a (VFR_HUD); with a horizontal wind w, |v - w| = a for every report. Carriers orbiting at
different headings make that a well-posed least-squares problem in w (Gauss-Newton from the
last estimate), solved over the last `window_s` of reports of the whole team; the wind's rate
is the slope of a straight line through the estimates of the last `rate_window_s`.

Decision. Every `check_every_s`, once the estimate has moved `min_change_mps` (and three times
the estimates' own scatter about their trend) from the wind of the plan the team will be on (the hold it flies, or the one its transition under way ends on),
the watch predicts the wind when a new plan could be fully in place: a transition of one period
starting `planning_budget_s` on, or when the one under way ends (decided no earlier than
`planning_budget_s` before it, on the freshest wind). The rate counts only along the way the
wind has moved, and only onward: turbulence moves an estimate and its rate about as much, in any
direction. If that plan's orbit breaks a limit in the predicted wind (planner.wind.wind_margin),
the watch plans for the wind predicted at the transition's end, at most `step_max_mps` from the
plan's (or as far as the wind at the switch: a wind still rising is followed in steps), with
planner.wind.replan, and measures how long the planning took against the flight time it had.

The planning runs on a thread so that the setpoints keep flowing; a plan not ready by its
switch is dropped and the team flies on. In lockstep the flight is held to real time while a
plan is being made (send_limit), so the planning has the wall time it would have in flight:
whether a plan was ready is then as in real time, and a flight whose plans are all ready well
inside the budget is the same flight, bit for bit, on any machine.

Telemetry is used only up to `lag_s` before the decision's time: in lockstep every carrier's
report of that time has reached the streamer by then, so the decision does not depend on how
the processes were scheduled.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..planner.plan import Plan
from ..planner.route import RoutePlan
from ..planner.wind import as_route, replan, wind_margin


@dataclass(frozen=True)
class WindWatchConfig:
    check_every_s: float = 1.0  # how often the watch decides (flight time)
    window_s: float = 4.0  # the reports one estimate is made of
    rate_window_s: float = 10.0  # the estimates the wind's rate is fitted to
    planning_budget_s: float = 8.0  # from a decision to its transition's start (flight time)
    min_change_mps: float = 0.5  # no replan for a smaller change from the plan's wind
    step_max_mps: float = 2.0  # one replan moves the plan's wind at most this far (about what n10's orbit tolerates)
    extrapolate_max_s: float = 45.0  # the rate is carried at most this far ahead (a long budget made 13 m/s of a 5 m/s wind)
    lag_s: float = 0.75  # telemetry used only up to this long before the decision


def estimate_wind(vel_ned_mps: np.ndarray, airspeed_mps: np.ndarray, w0_ned_mps: np.ndarray | None = None,
                  iters: int = 8) -> tuple[np.ndarray, float]:
    """The horizontal wind (3,) NED m/s (down 0) that best explains ground velocities (K, 3) and
    airspeeds (K,) by |v - w| = a (Gauss-Newton from w0), and the RMS residual (m/s)."""
    v = np.asarray(vel_ned_mps, float)
    a = np.asarray(airspeed_mps, float)
    w = np.zeros(3) if w0_ned_mps is None else np.array(w0_ned_mps, float)
    w[2] = 0.0
    for _ in range(iters):
        d = v - w
        norm = np.maximum(np.linalg.norm(d, axis=1), 1e-6)
        r = norm - a
        J = -d[:, :2] / norm[:, None]
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        w[:2] += step
        if np.abs(step).max() < 1e-6:
            break
    res = np.linalg.norm(v - w, axis=1) - a
    return w, float(np.sqrt(np.mean(res**2)))


ADOPT_BEFORE_S = 0.6
"""A new plan is taken this long before its transition begins (more than the streamer's lead, so
no setpoint already sent changes)."""


def _trend(t_s: np.ndarray, w_ned_mps: np.ndarray, z: float = 3.0) -> tuple[np.ndarray, float]:
    """(the slope (3,) of a straight line through the estimates, per horizontal axis, where it
    stands out of their scatter by z standard errors, else 0; the scatter about the lines, m/s
    RMS over both axes). Turbulence moves a short window's estimate by a metre per second and
    back, which is no trend to plan for."""
    dt = t_s - t_s.mean()
    sxx = float(np.sum(dt * dt))
    rate = np.zeros(3)
    sq = 0.0
    for k in range(2):
        slope, icpt = np.polyfit(dt, w_ned_mps[:, k], 1)
        resid = w_ned_mps[:, k] - (slope * dt + icpt)
        sq += float(np.sum(resid**2))
        se = math.sqrt(float(np.sum(resid**2)) / max(len(dt) - 2, 1) / sxx)
        if abs(slope) > z * se:
            rate[k] = slope
    return rate, math.sqrt(sq / max(len(dt) - 2, 1))


class WindWatch:
    """Watches the wind for the streamer: observe() each carrier's velocity and airspeed reports,
    poll(t) at its setpoint ticks; poll returns the new TargetSource (a RoutePlan) once a replan
    is due to be flown, else None. summary() is what it saw and did (the streamer's report)."""

    def __init__(self, plan: Plan, cfg: WindWatchConfig = WindWatchConfig(), log=None):
        self.cfg = cfg
        self.route: RoutePlan = as_route(plan)
        self.mission = plan.mission
        self.log = log or (lambda s: None)
        self._vel: dict[int, deque] = {}
        self._air: deque = deque()
        self._estimates: deque = deque()
        self._next_check = cfg.check_every_s
        self._pending = None  # the replan being made: its decision, switch time, winds, thread and result
        self.w_hat = np.zeros(3)
        self.replans: list[dict] = []
        self.refusals: list[dict] = []
        self.estimates: list[tuple[float, list[float], float]] = []

    # --- telemetry
    def observe_velocity(self, i: int, t_s: float, vel_ned_mps) -> None:
        self._vel.setdefault(i, deque()).append((float(t_s), np.asarray(vel_ned_mps, float)))

    def observe_airspeed(self, i: int, t_s: float, airspeed_mps: float) -> None:
        self._air.append((float(t_s), i, float(airspeed_mps)))

    def _window(self, cut_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Each airspeed report in (cut - window, cut] paired with its carrier's velocity report of
        the same time (VFR_HUD comes with the clock of the position report it follows)."""
        lo = cut_s - self.cfg.window_s
        while self._air and self._air[0][0] <= lo:
            self._air.popleft()
        for q in self._vel.values():
            while q and q[0][0] <= lo - 1.0:
                q.popleft()
        vs, as_ = [], []
        for t, i, a in self._air:
            if t > cut_s:
                break
            q = self._vel.get(i)
            if not q:
                continue
            match = next((v for tv, v in reversed(q) if tv <= t + 1e-9), None)
            if match is not None:
                vs.append(match)
                as_.append(a)
        return np.array(vs).reshape(-1, 3), np.array(as_)

    # --- decisions
    def poll(self, t_s: float) -> RoutePlan | None:
        """At flight time t_s (the tick being sent): the route to fly from now on, when it changes."""
        if self._pending is not None and t_s >= self._pending["switch_s"] - ADOPT_BEFORE_S:
            return self._adopt()
        if t_s < self._next_check:
            return None
        check = self._next_check
        self._next_check = check + self.cfg.check_every_s
        self._decide(check)
        return None

    def finish_planning(self) -> None:
        """For a driver with no clock to keep (a test feeding the watch synthetic telemetry): wait
        for the plan being made, as if the planning took no flight time."""
        if self._pending is not None:
            self._pending["thread"].join()

    def send_limit(self) -> float:
        """Lockstep: the latest flight time whose setpoints may be sent now. While a plan is being
        made the flight is held to real time from its decision, so that the planning has the
        wall time it would have in flight (and the host is never kept waiting for setpoints)."""
        p = self._pending
        if p is None or not p["thread"].is_alive():
            return np.inf
        return p["decided_s"] + (time.perf_counter() - p["wall_start"])

    def _decide(self, t_s: float) -> None:
        cfg = self.cfg
        v, a = self._window(t_s - cfg.lag_s)
        if len(a) < 6:
            return
        self.w_hat, res = estimate_wind(v, a, self.w_hat)
        self._estimates.append((t_s, self.w_hat.copy()))
        while self._estimates and self._estimates[0][0] < t_s - cfg.rate_window_s:
            self._estimates.popleft()
        self.estimates.append((t_s, self.w_hat.tolist(), res))
        if self._pending is not None or self._estimates[0][0] > t_s - cfg.rate_window_s + cfg.check_every_s + 1e-9:
            return  # a rate only from a full window of estimates
        ts = np.array([e[0] for e in self._estimates])
        ws = np.array([e[1] for e in self._estimates])
        # The estimate is of the wind about lag + window / 2 ago; brought forward by its rate it
        # overshot the end of a ramp (a plan for 8.4 m/s in a wind that stopped at 5), so it is not.
        w_now = self.w_hat
        last = self.route.segments[-1]  # the hold the team is on, or will be when its transition ends
        if last.t0_s > t_s + cfg.planning_budget_s:
            return  # the next move is decided no earlier than it must be: on the freshest wind
        orbit = last.a
        moved = w_now - orbit.wind_ned_mps
        trend, scatter = _trend(ts, ws)
        if np.linalg.norm(moved[:2]) < max(cfg.min_change_mps, 3.0 * scatter):
            return  # the wind has not left the plan's (nor its own scatter) yet: a rate alone is turbulence as often as a trend
        # the rate counts only along the way the wind has moved, and only onward
        u = moved / np.linalg.norm(moved)
        rate = max(0.0, float(np.dot(trend, u))) * u
        switch = max(t_s + cfg.planning_budget_s, last.t0_s)
        horizon = switch - t_s + orbit.period_s
        w_pred = w_now + rate * min(horizon, cfg.extrapolate_max_s)
        name, margin = wind_margin(orbit, self.mission, w_pred)
        change = w_pred - orbit.wind_ned_mps
        if margin > 0:
            return
        w_from = w_now + rate * min(switch - t_s, cfg.extrapolate_max_s)
        # at most step_max_mps from the plan's wind, but never short of the wind at the switch
        reach = max(cfg.step_max_mps, float(np.dot(w_from - orbit.wind_ned_mps, change / np.linalg.norm(change))))
        w_to = orbit.wind_ned_mps + change * min(1.0, reach / np.linalg.norm(change))
        late = wind_margin(orbit, self.mission, w_from)[1] <= 0  # the wind will have outrun the plan by the switch
        holder = {}
        route = self.route

        def work():
            w0 = time.perf_counter()
            holder["result"] = replan(route, switch, w_from, w_to, uncertified_ok=late)
            holder["planning_s"] = time.perf_counter() - w0

        th = threading.Thread(target=work, daemon=True)
        self._pending = {"decided_s": t_s, "switch_s": switch, "wind_ned_mps": w_now, "rate": rate.copy(),
                         "predicted_ned_mps": w_pred, "binding": name, "margin": margin, "thread": th, "holder": holder,
                         "wall_start": time.perf_counter()}
        self.log(f"wind watch: at t = {t_s:.1f} s the wind is {np.round(w_now[:2], 2).tolist()} m/s, rising "
                 f"{np.linalg.norm(rate):.3f} m/s^2; the plan flown breaks {name} ({margin:+.3f}) in the "
                 f"{np.round(w_pred[:2], 2).tolist()} m/s predicted {horizon:.0f} s on: planning for "
                 f"{np.round(w_to[:2], 2).tolist()} m/s from t = {switch:.1f} s")
        th.start()

    def _adopt(self) -> RoutePlan | None:
        p = self._pending
        self._pending = None
        rec = {"decided_s": p["decided_s"], "switch_s": p["switch_s"], "wind_estimate_ned_mps": p["wind_ned_mps"].tolist(),
               "wind_rate_ned_mps2": p["rate"].tolist(), "predicted_ned_mps": p["predicted_ned_mps"].tolist(),
               "binding_if_kept": p["binding"], "margin_if_kept": p["margin"], "planning_s": p["holder"].get("planning_s"),
               "planning_budget_s": self.cfg.planning_budget_s, "wall_s_decision_to_adoption": time.perf_counter() - p["wall_start"]}
        if p["thread"].is_alive():  # not ready in time (planning_s None): the team flies on, the thread's result dropped
            rec["refused"] = "the plan was not ready by its switch"
            self.refusals.append(rec)
            self.log("wind watch: the new plan was not ready by its switch; flying on")
            return None
        route, info = p["holder"]["result"]
        if route is None:
            rec["refused"] = info
            self.refusals.append(rec)
            self.log(f"wind watch: no new plan ({info}); flying on")
            return None
        rec.update(info.summary())
        self.replans.append(rec)
        self.route = route
        self.log(f"wind watch: planned in {rec['planning_s']:.2f} s (budget {self.cfg.planning_budget_s:g} s of flight); "
                 f"transition {info.start_s:.1f}-{info.end_s:.1f} s ({info.span_periods:g} periods) to the plan for "
                 f"{np.round(info.wind_to_ned_mps[:2], 2).tolist()} m/s")
        return route

    def summary(self) -> dict:
        """Every replan flown and refused, and the estimates; a plan still being made when the
        flight ended is listed with the refusals ("pending")."""
        refused = list(self.refusals)
        p = self._pending
        if p is not None:
            refused.append({"decided_s": p["decided_s"], "switch_s": p["switch_s"], "planning_s": p["holder"].get("planning_s"),
                            "wind_estimate_ned_mps": p["wind_ned_mps"].tolist(), "predicted_ned_mps": p["predicted_ned_mps"].tolist(),
                            "refused": "pending: the flight ended before its switch"})
        return {"replans": self.replans, "refused": refused, "estimates": self.estimates}
