"""Figures: the paper's scenarios, sweep maps and tuning plots (read results, build nothing)."""
