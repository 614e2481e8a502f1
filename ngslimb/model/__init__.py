"""The model's data (SPEC §1): viscosity μ, growth S, surface tension γ, force f, and the fields' tables.

Formulas are compiled safely here; nothing in this layer imports NGSolve at import time.
"""
