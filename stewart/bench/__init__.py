"""Speed benchmarks, one module per suite."""
