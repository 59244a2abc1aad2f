"""Physical constants (SI units)."""

G_STANDARD = 9.80665  #: standard gravity, m/s²
