"""The model's data (SPEC §1): viscosity μ, growth S, surface tension γ, force f, the fields' tables,
and the units a scene is in.

Formulas are compiled safely here; nothing in this layer imports NGSolve at import time.
"""
