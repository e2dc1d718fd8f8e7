"""Baseline of Pfeiffer et al. 2018: lidar sector minima + goal -> (v, omega)."""
