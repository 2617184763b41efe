# transcode.yaml: decode a video and write it again as H.264 MP4, audio copied through.
#
#   streamreen run pipelines/transcode.yaml input=IN.mp4 output=OUT.mp4 [crf=20]
description: Decode a video and re-encode it as H.264 MP4 with its audio.
params:
  input: {help: the video to read}
  output: {help: the MP4 file to write}
  crf: {default: 20, help: "H.264 quality, 0-51, lower is better"}
nodes:
  src: {type: decoder, location: "${input}"}
  enc: {type: encoder, location: "${output}", crf: "${crf}"}
links:
  - src -> enc
