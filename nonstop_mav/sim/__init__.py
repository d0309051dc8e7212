"""The load-and-cable simulation: a 6-DoF rigid load on tension-only spring-damper cables,
coupled to pluggable carriers (nonstop_mav.carriers) in one loop."""
