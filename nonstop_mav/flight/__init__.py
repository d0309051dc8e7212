"""`nonstop-mav fly`: the MAVLink-hosted fleet (host), the streamer's process (streamer_process)
and the wiring of a whole flight over real UDP sockets (fly), the team it flies (team) and its
outcome: status and summary (status)."""
