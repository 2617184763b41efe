# camera-view.yaml: show a camera (or a file played live) over UDP and record it.
#
#   streamreen run pipelines/camera-view.yaml [device=/dev/video0] [port=5000] [output=camera.mp4]
#   ffplay udp://127.0.0.1:5000          (or: vlc udp://@:5000)
description: Stream a camera to a UDP port for viewing, recording it at the same time.
params:
  device: {default: "", help: "camera device; empty for the system default"}
  width: {default: 640, help: "camera width requested"}
  height: {default: 480, help: "camera height requested"}
  port: {default: 5000, help: UDP port on 127.0.0.1 to stream to}
  output: {default: camera.mp4, help: the recording}
nodes:
  cam: {type: webcam, device: "${device}", width: "${width}", height: "${height}"}
  split: {type: tee}
  view: {type: udpsink, port: "${port}"}
  rec: {type: encoder, location: "${output}"}
links:
  - cam -> split
  - split -> view
  - split -> rec
