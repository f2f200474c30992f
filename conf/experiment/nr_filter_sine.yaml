# @package _global_
# experiment=nr_filter trained on the paper's sine process alone: the band effect, a filter fitted to slow
# sines against the suite's faster families.
defaults:
  - nr_filter
  - override /trajectory: sine
preset: nr_filter_sine
