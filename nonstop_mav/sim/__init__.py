"""The simulation: the rigid load (rigid), its cables (cables), the load-and-cable physics between
the hooks (load), fleets of carriers behind one interface (fleet), the one loop (loop), the
flight log and CSV (log) and the flight's figures (metrics)."""
