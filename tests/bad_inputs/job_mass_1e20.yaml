tool:
  mass_kg: 1e20
