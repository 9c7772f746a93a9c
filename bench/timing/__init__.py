"""pytest-benchmark timing files (bench_*.py), run by `python -m bench timing`.

They are not collected by the normal test run (testpaths = ["tests"] and
their names do not match test_*.py). Run them by hand with

    BENCH_TIMING_CONFIG='{"robots": ["op3"], "libraries": ["pinocchio"]}' \\
    python -m pytest bench/timing -p no:cacheprovider -o python_files='bench_*.py' \\
        --benchmark-disable-gc --benchmark-json=timing.json

config.py documents the configuration keys.
"""
