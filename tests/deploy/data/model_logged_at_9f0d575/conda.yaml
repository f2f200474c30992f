channels:
- conda-forge
dependencies:
- python=3.11.7
- pip<=26.3
- pip:
  - mlflow==3.18.0
  - torch==2.13.0+cpu
  - lightning==2.6.6
  - numpy==2.4.6
  - pandas==3.1.2
  - numba==0.68.1
  - hydra-core==1.3.8
  - omegaconf==2.3.1
name: mlflow-env
