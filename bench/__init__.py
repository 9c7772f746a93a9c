"""The benchmark suite: adapters, workloads, protocols, results and report."""
