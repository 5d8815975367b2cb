# Replay a Watch-n-Patch recording folder (data_HH-MM-SS) as a frame source.
_target_: wbtm.runtime.sources.ReplaySource
path: ???
realtime: false      # true: 30 fps pacing, late frames dropped like a live sensor
fps: 30.0
speed: 1.0
drop_late: true
images: true
start: 0
stop: null
