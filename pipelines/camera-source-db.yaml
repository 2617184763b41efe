# camera-source-db.yaml: build the source database of a user from the webcam.
#
#   streamreen run pipelines/camera-source-db.yaml db=USER.srcdb [frames=300] [device=/dev/video0]
#
# Look at the camera at rest for a moment, then go through expressions; the recording
# stops after `frames` frames (or at Ctrl-C, which still writes the database).
description: Record the user from the webcam and store the source database.
params:
  db: {help: the source database file to write (.srcdb)}
  device: {default: "", help: "camera device; empty for the system default"}
  width: {default: 640, help: "camera width requested"}
  height: {default: 480, help: "camera height requested"}
  frames: {default: 300, help: "frames to record (300 = 10 s at 30 fps)"}
nodes:
  cam: {type: webcam, device: "${device}", frames: "${frames}", width: "${width}", height: "${height}"}
  take: {type: queue, max_size: 1000}
  track: {type: tracker, mode: causal}
  store: {type: srcdb, location: "${db}"}
links:
  - cam -> take -> track -> store
