# python -m proact.bench validate: load and check every case of a suite.
suite: ${core:DEFAULT_BENCH_SUITE}
