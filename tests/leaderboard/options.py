"""The leaderboard options the tests share, and what a leaderboard wrote."""

TINY = ["--seeds", "2", "--budget", "40", "--optimizers", "pso,lmpso", "--quiet"]
#: Leaves out the long-budget ranking, the best-known searches, the robust track and the references.
MAIN_ONLY = ["--long-budget", "0", "--best-known-budget", "0", "--robust-seeds", "0", "--no-references"]
#: The tiny leaderboard's long-budget, best-known and robust-track runs (the references are
#: tested on their own: each plays 216 episodes at Python speed).
TINY_LONG = ["--long-budget", "80", "--long-seeds", "2", "--best-known-budget", "100", "--robust-seeds", "1",
             "--no-references"]


def written_files(out):
    """Every file the report wrote (not the store, the RL agents or timing.json), as bytes."""
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file() and p.name != "timing.json"}
