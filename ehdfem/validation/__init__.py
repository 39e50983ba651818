"""Closed-form and semi-analytic reference solutions used for validation.

==================  ============================================================
module              responsibility
==================  ============================================================
``analytic``        long- and short-bearing solutions, the pocketed JFO slider
``squeeze``         squeeze-film references: oscillating fronts, short-bearing squeeze
``convergence``     Richardson extrapolation and error estimates of refinement sequences
==================  ============================================================
"""
