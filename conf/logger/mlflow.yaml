# MLflow store. null: $MLFLOW_TRACKING_URI, else sqlite:///<project>/mlflow.db (MLflow 3 refuses ./mlruns).
tracking_uri: null
artifact_location: null   # for a new experiment; null: <project>/mlartifacts
experiment_name: stewart
