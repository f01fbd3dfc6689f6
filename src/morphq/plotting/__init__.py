"""Figures; the only package that imports matplotlib. One module per topic (aero, learning)."""
