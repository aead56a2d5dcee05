# Beyond the paper: cardiac-like motion, 10 mm peak to peak at 75 beats/min (peaks ~100 mm/s).
motion:
  path: cardiac
  periodic_amplitude_mm: 10
  cardiac_period_s: 0.8
