"""Where an MLflow model logged before models from code (stewart at 9f0d575 and earlier) finds its class.

Those models hold a pickle that names ``stewart.registry.ForwardKinematicsPyfunc``; models logged since are
built from code (:mod:`stewart.deploy.pyfunc_model`) and name no class. Keep this alias while such models
are in use.
"""

from stewart.deploy.pyfunc import ForwardKinematicsPyfunc

__all__ = ["ForwardKinematicsPyfunc"]
