"""The ``thermal-bench`` command line: evaluate gain sets, tune, and build the leaderboard."""
