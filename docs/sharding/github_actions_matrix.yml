# One benchmark run split over a GitHub Actions matrix: job K of N runs
# `python -m bench run --shard K/N` and uploads its folder; a last job downloads the N folders
# and merges them into one results folder and its report (bench/shard.py, bench/merge.py).
# Copy to .github/workflows/ to use it. Every job must get the same options (profile, robots,
# libraries, seed): merge refuses shards of different runs; each results row names its machine.
name: benchmark (sharded)
on: workflow_dispatch

jobs:
  shard:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - run: python -m pip install ".[bench]"
      - run: python -m bench run --profile quick --shard ${{ matrix.shard }}/4 --out part${{ matrix.shard }}
      - uses: actions/upload-artifact@v4
        with:
          name: part${{ matrix.shard }}
          path: part${{ matrix.shard }}
          include-hidden-files: false

  merge:
    needs: shard
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - run: python -m pip install ".[bench]"
      - uses: actions/download-artifact@v4
        with:
          pattern: part*
      - run: python -m bench merge part1 part2 part3 part4 --out merged
      - uses: actions/upload-artifact@v4
        with:
          name: results
          path: merged
