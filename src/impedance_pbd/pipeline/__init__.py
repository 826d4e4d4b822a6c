"""See the package docstring of impedance_pbd."""
