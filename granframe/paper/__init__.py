"""The seed paper as a package: its scenarios (TOML package data), the runs that reproduce it, the
Appendix calculation, the claims with their criteria, the figures, the tables and the report.

``granframe reproduce`` (:func:`granframe.paper.reproduce.main`) regenerates all of it.
"""
