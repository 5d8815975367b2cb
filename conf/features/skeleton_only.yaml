# Skeleton-only corpora (no RGB-D frames needed or read): object_words are None.
defaults:
  - default
  - _self_

objects:
  enabled: false
