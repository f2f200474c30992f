"""The committed reports, one module each, built from MLflow runs; and what they share."""
