"""``swarm-ta leaderboard``: policies scored on a versioned task suite (suite.py, suites/*.toml),
normalised by the exact optimum (scoring.py), as a leaderboard table and figure (figure.py); the
runs and the files: run.py."""
