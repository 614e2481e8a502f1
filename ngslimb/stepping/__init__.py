"""Time stepping of the boundary (12), (27): the integrators, how the points follow v_h, one state's velocities.
"""
