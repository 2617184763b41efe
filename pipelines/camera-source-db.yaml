# camera-source-db.yaml: build the source database of a user from the webcam.
#
#   streamreen run pipelines/camera-source-db.yaml db=USER.srcdb [seconds=10] [device=/dev/video0]
#
# Look at the camera at rest for a moment, then go through expressions; the recording
# stops after `seconds` (or Ctrl-C, which still writes the database).
description: Record the user from the webcam and store the source database.
params:
  db: {help: the source database file to write (.srcdb)}
  device: {default: "", help: "camera device; empty for the system default"}
  frames: {default: 300, help: "frames to record (300 = 10 s at 30 fps)"}
nodes:
  cam: {type: webcam, device: "${device}"}
  take: {type: queue, max_size: 1000}
  track: {type: tracker, mode: causal}
  count: {type: identity}
  store: {type: srcdb, location: "${db}"}
links:
  - cam -> take -> track -> count -> store
