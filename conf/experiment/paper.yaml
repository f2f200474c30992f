# @package _global_
# The paper's experiment: every group at its paper default.
preset: paper
