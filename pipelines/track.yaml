# track.yaml: 68 stabilised landmarks on every frame of a video, as JSON lines and drawn on a video.
#
#   streamreen run pipelines/track.yaml input=CLIP.mp4 [landmarks=landmarks.jsonl] [output=tracked.mp4]
description: Track the face of a video; write the landmarks per frame and a video with them drawn.
params:
  input: {help: the video to track}
  landmarks: {default: landmarks.jsonl, help: "JSON lines: per frame index, pts, landmarks, raw landmarks, box, confidence"}
  output: {default: tracked.mp4, help: the video with corrected (green) and raw (red) landmarks drawn}
  mode: {default: auto, help: "correction mode: auto, causal or bidirectional"}
nodes:
  src: {type: decoder, location: "${input}"}
  track: {type: tracker, mode: "${mode}"}
  split: {type: tee}
  meta: {type: metasink, location: "${landmarks}"}
  draw: {type: drawlandmarks}
  enc: {type: encoder, location: "${output}"}
links:
  - src -> track -> split
  - split -> meta
  - split -> draw -> enc
