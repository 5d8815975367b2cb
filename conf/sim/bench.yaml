# The default simulated benchmark of wbtm-eval: enough videos for the detection part of the
# protocol to mean something. Like the paper, 10 forgotten training videos per scene choose the
# forget_score threshold; 20 test videos per scene (5 full, 15 forgotten) make one FA-Acc step
# 5 points instead of the small preset's 14. Actions at the paper preset's pace (0.7): at the
# small preset's 0.25 the forgettable actions (turn-off-monitor, put-back-to-fridge...: the
# last step of a chain, done where the person already stands) last 7 to 14 frames, less than
# one 20-frame clip, so no clip-level model can give them a topic.
preset: bench
seed: 0
splits:
  - {scene: office, train_full: 20, train_forgotten: 10, test_full: 5, test_forgotten: 15}
  - {scene: kitchen, train_full: 20, train_forgotten: 10, test_full: 5, test_forgotten: 15}
duration_scale: 0.7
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
