"""The boundary curve Γ1 and its representations: numpy and scipy only, no NGSolve.

The tracked points A0…AM (:class:`~ngslimb.curve.boundary.Boundary`), the paper's cubic
spline, the boundary representations by name (``numerics.curvature``), the starting
shapes, and the placement of points along Γ1 (``numerics.redistribute``).
"""
