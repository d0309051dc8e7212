"""`nonstop-mav sweep`: campaigns of many lockstep flights of one plan in drawn worlds (spec),
one run each (runs), on a Dask cluster with a resumable store (sweep)."""
