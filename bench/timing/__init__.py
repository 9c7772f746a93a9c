"""pytest-benchmark timing files (test_*.py), run by `python -m bench timing` or by hand:

    pytest bench/timing -k "op3 and pinocchio"
    pytest bench/timing --robot op3 --library pinocchio --benchmark-autosave
    pytest bench/timing --robot op3 --library pinocchio --benchmark-compare --benchmark-histogram

The normal test run does not collect them (testpaths = ["tests"]). conftest.py documents the
options, config.py the configuration the timing step passes in $BENCH_TIMING_CONFIG.
"""
