# Seed paper Table I, "Static Test": the 4-marker tool fixture held still.
motion:
  path: static
