# wbtm-watch: watch a frame source, detect forgotten actions with a trained bundle, remind by
# pointing the laser. Example (everything simulated; runtime=sim because a replay's skeleton
# stream stops at its last frame, and runtime/default's interlock refuses the laser once the
# bodies are older than safety.heads_stale_s):
#   wbtm-watch source=replay source.path=DATA/office/data_10-56-19 runtime=sim
#     runtime.serial_url=ptsim:// checkpoint=RUN/office/model.pt corpus=FEATURES/office
#     data_root=DATA
defaults:
  - watch_schema
  - watch_app       # job name, --help, logging (wbtm/cli/_app.py)
  - runtime: default
  - source: replay
  - detect: default            # detection settings shared with wbtm-eval and wbtm-train
  - _self_
checkpoint: ""                 # wbtm-train's model.pt (any model: wbtm, catm, lda, hmm)
corpus: ""                     # the scene folder written by wbtm-features (corpus + dictionaries)
data_root: ""                  # the dataset of the corpus: class names, training frames
threshold: null                # fixed claim threshold (null: the calibration stored with the model)
device: cpu
remind_without_box: false      # also report a forgotten action whose object was not found
