"""The intra-environment threaded path: one swarm's robots split over numba's threads."""
