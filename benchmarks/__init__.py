"""The harness that scores every controller on the same seeded tasks, and the
throughput benchmarks."""
