"""MLflow: where runs go (`spec`, which loads no MLflow), the store, runs that always end, heartbeats and stale runs,
and run queries."""
