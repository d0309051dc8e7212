"""PNG plots of plans and flights (matplotlib, Agg backend: no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .mission import Mission  # noqa: E402
from .planner.kinematics import Orbit  # noqa: E402
from .sim.log import FlightLog  # noqa: E402
from .sim.metrics import load_errors  # noqa: E402


def plot_orbit_3d(orbit: Orbit, path: Path, title: str = "") -> None:
    """3D view (NED drawn as north, east, up) of every carrier's orbit around the load."""
    s = np.linspace(0, 2 * np.pi, 361)
    kin = orbit.at_phase(s)
    att = orbit.attachment_ned_m()
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    colors = plt.cm.tab10(np.arange(orbit.n) % 10)
    k0 = orbit.at_phase(np.array([0.0]))
    for i in range(orbit.n):
        p = kin.pos_ned_m[:, i]
        ax.plot(p[:, 1], p[:, 0], -p[:, 2], color=colors[i], lw=1.5, label=f"carrier {i}")
        h = k0.pos_ned_m[0, i]
        ax.plot([att[i, 1], h[1]], [att[i, 0], h[0]], [-att[i, 2], -h[2]], color="k", lw=0.8)
        ax.scatter([h[1]], [h[0]], [-h[2]], color=colors[i], s=25, edgecolor="k")
    ring = np.vstack([att, att[:1]])
    ax.plot(ring[:, 1], ring[:, 0], -ring[:, 2], "k--", lw=0.8)
    c = orbit.load_pos_ned_m
    ax.scatter([c[1]], [c[0]], [-c[2]], marker="x", color="k", s=60, label="load CoM")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("height above ground [m]")
    xy = kin.pos_ned_m[..., :2].reshape(-1, 2)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    mid, span = (lo + hi) / 2, (hi - lo).max() / 2 + 5
    top = float((-kin.pos_ned_m[..., 2]).max()) + 10
    ax.set_xlim(mid[1] - span, mid[1] + span)
    ax.set_ylim(mid[0] - span, mid[0] + span)
    ax.set_zlim(0, top)
    ax.set_box_aspect((1, 1, top / (2 * span)))
    ax.set_title(title or "carrier orbits (cables at phase 0)")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_profiles(orbit: Orbit, m: Mission, path: Path, title: str = "") -> None:
    """Airspeed, bank and tension of every carrier against phase, with the limits drawn."""
    s = np.linspace(0, 2 * np.pi, 721)
    kin = orbit.at_phase(s)
    ac = m.aircraft
    deg = np.degrees(s)
    fig, axs = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    rows = [
        (kin.airspeed_mps, "airspeed [m/s]", [ac.airspeed_min_mps, ac.airspeed_max_mps]),
        (np.degrees(kin.bank_rad), "bank [deg]", [-ac.bank_max_deg, ac.bank_max_deg]),
        (kin.tension_n, "cable tension [N]", [ac.tension_min_n, ac.tension_max_n]),
    ]
    for ax, (y, label, lims) in zip(axs, rows):
        for i in range(orbit.n):
            ax.plot(deg, y[:, i], lw=1.2, label=f"carrier {i}")
        for lim in lims:
            ax.axhline(lim, color="r", ls="--", lw=1.0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7, ncol=5, loc="upper right")
    axs[-1].set_xlabel("orbit phase s [deg]")
    axs[0].set_title(title or f"period {orbit.period_s:.1f} s; red dashed: limits")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_flight(log: FlightLog, orbit: Orbit, path: Path, title: str = "", airspeed_limits=None, tension_limits=None,
                load_ref_ned_m=None) -> None:
    """Load position and attitude error (from the held pose, or load_ref_ned_m (steps, 3) where
    the load is meant to be), cable tensions and airspeeds against time."""
    ref = np.broadcast_to(orbit.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m, log.load_pos_ned_m.shape)
    pe, ae = load_errors(log, ref, orbit.R_ned_from_frd)
    t = log.time_s
    fig, axs = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    axs[0].plot(t, pe, color="k", lw=1.0, label="|position error|")
    for j, name in enumerate("NED"):
        axs[0].plot(t, log.load_pos_ned_m[:, j] - ref[:, j], lw=0.8, label=f"{name} error")
    axs[0].set_ylabel("load position error [m]")
    axs[0].legend(fontsize=7, ncol=4)
    axs[1].plot(t, ae, color="k", lw=1.0)
    axs[1].set_ylabel("load attitude error [deg]")
    for i in range(log.n):
        axs[2].plot(t, log.tension_n[:, i], lw=0.8, label=f"cable {i}")
        axs[3].plot(t, log.airspeed_mps[:, i], lw=0.8, label=f"carrier {i}")
    axs[2].set_ylabel("cable tension [N]")
    axs[3].set_ylabel("airspeed [m/s]")
    for ax, lims in ((axs[2], tension_limits), (axs[3], airspeed_limits)):
        for lim in lims or ():
            ax.axhline(lim, color="r", ls="--", lw=1.0)
    axs[2].legend(fontsize=7, ncol=5)
    for ax in axs:
        ax.grid(alpha=0.3)
        for k in range(1, int(t[-1] / orbit.period_s) + 1):
            ax.axvline(k * orbit.period_s, color="0.7", lw=0.6, ls=":")
    axs[-1].set_xlabel("time [s] (dotted: orbit periods)")
    axs[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweep(rows: list[dict], factors: list[str], path: Path, title: str = "") -> None:
    """A campaign at a glance: the distributions of the load's worst position and attitude
    errors over the runs, and the share of runs whose status is ok against each varied factor
    (five equal bins of the factor's drawn range)."""
    flown = [r for r in rows if r.get("status") not in ("failed", None) and r.get("load_position_error_max_m") is not None]
    ncol = 2 + max(len(factors), 0)
    cols = min(ncol, 4)
    nrow = int(np.ceil(ncol / cols))
    fig, axes = plt.subplots(nrow, cols, figsize=(4.2 * cols, 3.4 * nrow), squeeze=False)
    axs = axes.ravel()
    pe = np.array([r["load_position_error_max_m"] for r in flown], float)
    ae = np.array([r["load_attitude_error_max_deg"] for r in flown], float)
    for ax, x, lab in ((axs[0], pe, "load position error, max [m]"), (axs[1], ae, "load attitude error, max [deg]")):
        if x.size:
            ax.hist(x, bins=min(30, max(5, x.size // 4)), color="tab:blue", edgecolor="k", lw=0.5)
            ax.axvline(np.median(x), color="k", ls="--", lw=1, label=f"median {np.median(x):.3g}")
            ax.legend(fontsize=8)
        ax.set_xlabel(lab)
        ax.set_ylabel("runs")
    ok = np.array([r["status"] == "ok" for r in flown])
    for ax, name in zip(axs[2:], factors):
        v = np.array([r.get(f"factor_{name}", np.nan) for r in flown], float)
        good = np.isfinite(v)
        if good.sum() >= 2 and v[good].max() > v[good].min():
            edges = np.linspace(v[good].min(), v[good].max(), 6)
            idx = np.clip(np.digitize(v[good], edges) - 1, 0, 4)
            share = [ok[good][idx == j].mean() if np.any(idx == j) else np.nan for j in range(5)]
            counts = [int(np.sum(idx == j)) for j in range(5)]
            mid = 0.5 * (edges[1:] + edges[:-1])
            ax.bar(mid, share, width=0.9 * (edges[1] - edges[0]), color="tab:green", edgecolor="k", lw=0.5)
            for x, s, c in zip(mid, share, counts):
                if np.isfinite(s):
                    ax.text(x, s + 0.02, f"{c}", ha="center", fontsize=7)
        ax.set_ylim(0, 1.1)
        ax.set_xlabel(name)
        ax.set_ylabel("share of runs ok (n per bar)")
    for ax in axs[ncol:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_route_3d(route, path: Path, title: str = "", log: FlightLog | None = None) -> None:
    """3D view (north, east, up) of a route (planner.route.RoutePlan): the load's goal and every
    carrier's planned path over the whole route, the segments' starts marked; with `log`, the
    load's flown path too."""
    t = np.arange(0.0, route.duration_s, 0.25)
    kin, x, _, _ = route.at_route_phase(route.phase_of_time(t))
    fig = plt.figure(figsize=(10, 7))
    ax = fig.add_subplot(projection="3d")
    colors = plt.cm.tab10(np.arange(route.n) % 10)
    for i in range(route.n):
        p = kin.pos_ned_m[:, i]
        ax.plot(p[:, 1], p[:, 0], -p[:, 2], color=colors[i], lw=0.6, alpha=0.8, label=f"carrier {i}")
    ax.plot(x[:, 1], x[:, 0], -x[:, 2], "k", lw=2.0, label="load goal")
    if log is not None:
        lp = log.load_pos_ned_m
        ax.plot(lp[:, 1], lp[:, 0], -lp[:, 2], color="tab:red", lw=1.0, ls="--", label="load flown")
    for sg in route.segments:
        c = sg.x0_ned_m
        ax.scatter([c[1]], [c[0]], [-c[2]], color="k", s=15)
        ax.text(c[1], c[0], -c[2] + 3.0, sg.kind, fontsize=7)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("height above ground [m]")
    # equal horizontal scale: the route is long and narrow
    lo, hi = np.min(kin.pos_ned_m[..., :2], axis=(0, 1)), np.max(kin.pos_ned_m[..., :2], axis=(0, 1))
    half = 0.5 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[1] - half, mid[1] + half)
    ax.set_ylim(mid[0] - half, mid[0] + half)
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_route_margins(route, margins: dict[str, np.ndarray], t_s: np.ndarray, path: Path, title: str = "") -> None:
    """Each constraint's worst normalised margin over the team along a route (planner.route.
    route_margins at times t_s), the segments shaded: where in the route a limit comes close."""
    fig, ax = plt.subplots(figsize=(11, 5))
    shade = {"hold": "0.93", "transition": "#fde9c9", "cruise": "#dceefb"}
    for sg in route.segments:
        ax.axvspan(sg.t0_s, min(sg.t1_s, t_s[-1]), color=shade[sg.kind], lw=0)
        ax.text(sg.t0_s + 1.0, 1.02, sg.kind, transform=ax.get_xaxis_transform(), fontsize=8)
    order = sorted(margins, key=lambda k: float(np.min(margins[k])))
    for k in order[:8]:  # the eight closest to their limits; the rest have room to spare
        ax.plot(t_s, margins[k], lw=1.0, label=f"{k} (min {float(np.min(margins[k])):+.3f})")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylim(min(-0.05, float(min(np.min(margins[k]) for k in order)) - 0.05), 1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("margin / limit (worst carrier)")
    ax.set_title(title, pad=18)
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
