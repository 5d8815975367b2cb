# The paper's WBTM: every clip draws its action- and object-topics on their own, z1 given z2,
# untempered words, no object sharing, c = 1: model=wbtm with its temporal-coherence switches off
# (docs/design.md, *Temporal coherence*). Schema: wbtm.models.spec.TopicModelSpec (1:1).
defaults:
  - wbtm
  - _self_

temporal_weight: 1.0                # c as chosen for the paper's sampler (docs/design.md)
sticky_chain: false
z1_objects: conditional
word_temper: none
object_sharing: 0.0
object_chain: false
init: lda                           # random topics + train.init_lda_sweeps LDA sweeps
