# Benchmarks report figures (docs/performance.md); they never gate CI.
# bench/transport is a script over nirtrack-probe (two real processes).
