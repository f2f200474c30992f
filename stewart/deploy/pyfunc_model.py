"""The code MLflow runs to build a logged model's pyfunc (MLflow's models from code).

A logged model keeps a copy of this file, not a pickle of a class, so moving or renaming the class never
breaks a model logged before; the class itself comes from the installed package.
"""

import mlflow

from stewart.deploy.pyfunc import ForwardKinematicsPyfunc

mlflow.models.set_model(ForwardKinematicsPyfunc())
