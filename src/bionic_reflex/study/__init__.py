"""Many runs: sweeps, tuning, their executors and result stores (the only room with processes)."""
