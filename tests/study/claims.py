"""What a spawned worker of the claims race runs: a module of its own, so that the worker imports the sweep's
queue and not the trainer a test module brings."""

import optuna

from stewart.study import worker
from stewart.study.storage import open_storage


def claim_all(url, name, claimed):
    storage = open_storage(url)
    study = optuna.load_study(study_name=name, storage=storage)
    numbers = []
    while (trial := worker._claim(study, storage)) is not None:
        numbers.append(trial.number)
    claimed.put(numbers)
