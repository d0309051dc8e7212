"""The streamer's own process: it reads the plan file the flight wrote and streams its orbit.

Plans are the planner's and the streamer is the MAVLink layer's, which knows none: this is
where the two meet (the orbit is the streamer's TargetSource).
"""

from __future__ import annotations

import signal

from ..mavlink.streamer import StreamReport, Streamer, StreamerConfig
from ..planner.plan_file import load_plan


def run_streamer_process(plan_path: str, cfg: StreamerConfig, result_queue, stop_event, ready_event=None) -> None:
    """Entry point of the streamer process; its report goes back on result_queue.

    Ctrl-C reaches the whole process group; the flight decides, and stops this process
    through stop_event, so the report still comes back.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        plan = load_plan(plan_path)
        s = Streamer(plan.orbit, plan.mission.origin, cfg)
        if ready_event is not None:
            ready_event.set()
        rep = s.run(stop_event)
    except Exception as e:  # noqa: BLE001 - the parent reports it as the run's status
        rep = StreamReport(status=f"streamer failed: {type(e).__name__}: {e}")
    result_queue.put(rep.__dict__)
