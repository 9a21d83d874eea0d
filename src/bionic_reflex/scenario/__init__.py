"""Scenarios as data: the config schema and its TOML form, the registry, presets, and build()."""
