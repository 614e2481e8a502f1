"""Meshes of Ω from the tracked points (Netgen): a new mesh, a moved mesh, their sizes, ``numerics.remesh``.
"""
