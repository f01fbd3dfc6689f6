"""Configurations shipped with the package (TOML files; the first line describes each)."""
