# The demo of `make demo` (wbtm-eval experiment=demo): both scenes at the bench preset's pace,
# fewer videos, so that it runs in minutes on 2 cores and still shows what wbtm does: actions
# segmented, a forgotten action detected and reminded (its picture in the run directory).
preset: demo
seed: 0
splits:
  - {scene: office, train_full: 10, train_forgotten: 3, test_full: 2, test_forgotten: 4}
  - {scene: kitchen, train_full: 10, train_forgotten: 3, test_full: 2, test_forgotten: 4}
duration_scale: 0.7          # the paper preset's pace: forgettable actions last over a clip
max_actions: 4               # the scene grammars allow up to 7
render: true
color_size: [480, 270]
depth_size: [256, 212]
jpeg_quality: 90
# difficulty knobs
noise_scale: 1.0
inferred_rate: 0.04
subject_variation: 1.0
view_jitter: 1.0
motion_variation: 1.0
fidget_prob: 0.3
depth_noise_mm: 1.5
color_noise: 3.0
n_jobs: 2
progress: true
