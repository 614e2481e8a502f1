"""Measuring errors: exact solutions, distances between boundaries, fitted orders, mass balance, inf-sup.

Tools on curves and on one solution; the runs they measure are made above.
"""
