# @package _global_
# The same swimmer under the day-night light cycle (paper Fig. 2b): photokinesis drives daily
# excursions of hundreds of sigma below the niche.
defaults:
  - single_swimmer_dark
  - _self_

light:
  enabled: true
