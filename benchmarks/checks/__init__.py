"""The project's own checks of itself: throughput benchmarks (perf and its cases, sbx and
PPO rates), the fuzz, the soak, the design checks and the viewer's browser check."""
