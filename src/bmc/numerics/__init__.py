"""Numerical helpers below the math core: polynomials, interpolation, zero-phase filters."""
