"""The finite elements and the solve on one mesh: the hybrid Stokes problem (18)–(25) and the fields' step.

Each option axis of the solve is a registry named after its scene key: ``numerics.element``
(:mod:`~ngslimb.fem.element`), ``numerics.kappa_at``, ``numerics.surface_tension``,
``numerics.skin``, ``physics.body_wall``, ``numerics.inverse``.
"""
