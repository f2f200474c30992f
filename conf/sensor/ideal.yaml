# The paper's inputs: the exact leg lengths, rates and accelerations.
defaults:
  - ideal_schema
  - _self_
name: ideal
