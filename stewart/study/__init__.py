"""Sweeps: Optuna studies over Hydra overrides, each trial one training run.

A grid study puts every grid point (× seed) that has not completed into the
study's queue, and workers claim queued trials one at a time through the
storage, so each point runs exactly once however many workers or hosts share
it. Rerunning the command resumes: completed points are skipped, failed and
interrupted ones run again. A TPE study runs until it has `n_trials` complete.

Each worker beats its trial's heartbeat every ``--heartbeat`` seconds; a trial
silent for three beats belongs to a dead worker. A worker whose queue runs dry
waits while other workers' trials run; it fails those that go stale, ends their
MLflow runs KILLED and runs their points again.
"""
