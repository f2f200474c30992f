"""MLflow: the store, runs that always end, heartbeats and stale runs, and run queries."""
