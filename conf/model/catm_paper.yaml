# The paper's CaTM: every clip draws its action-topic on its own (no object words), untempered
# words: model=catm with its temporal-coherence switches off (docs/design.md, *Temporal
# coherence*). Schema: wbtm.models.spec.TopicModelSpec (1:1).
defaults:
  - catm
  - _self_

temporal_weight: 1.0                # c as chosen for the paper's sampler (docs/design.md)
sticky_chain: false
z1_objects: conditional
word_temper: none
object_sharing: 0.0
init: lda                           # random topics + train.init_lda_sweeps LDA sweeps
