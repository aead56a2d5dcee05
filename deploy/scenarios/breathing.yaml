# Respiratory-like motion: 10 mm peak to peak, 4 s period, quick inhale and long exhale.
motion:
  path: breathing
  periodic_amplitude_mm: 10
  breathing_period_s: 4
