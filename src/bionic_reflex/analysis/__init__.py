"""Reading results: metrics of a run, the paper's claims as checks, the degradation table."""
