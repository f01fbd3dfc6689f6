"""Aerodynamic models: NACA 4-digit geometry, the constant-strength doublet panel method, XFOIL."""
