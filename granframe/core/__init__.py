"""The ground floor: particle-table layout, State, root finders, validators and errors (SI units)."""
