# preview.yaml: target | selected source frame | result, side by side, to a file or to UDP.
#
#   streamreen run pipelines/preview.yaml source=USER.mp4 target=ACTOR.mp4 output=PREVIEW.mp4
#   (for live viewing, replace the encoder by `udpsink port=5000` and watch udp://127.0.0.1:5000)
description: Reenact and show the target, the selected source frame and the result side by side.
params:
  source: {help: "the user's source video"}
  target: {help: the actor's target video}
  output: {help: the side-by-side video to write}
  window: {default: 0, help: "clustering window in frames; 0 = offline: the whole video, or windows of 2 GiB of pictures if it is longer"}
  person: {default: largest, help: "whose face to reenact: largest, central, or a picture (.jpg, .png) of the person: only they are reenacted, across cuts"}
  min_confidence: {default: 0.3, help: "tracker: below this fit confidence the face detector is asked again (the face is given up only when it finds none)"}
  detect_width: {default: 0, help: "tracker: frames wider than this are scaled down to it for face detection; 0 = no limit"}
  seam: {default: skin, help: "warper: the replaced region: skin (every feature of both faces, bounded in skin) or paper (the user's feature hull within the actor's; docs/transfer.md)"}
  glasses: {default: auto, help: "warper, seam=skin: auto keeps the actor's glasses rims on top of the new face where the faces of a track are found to wear them; keep: on every frame; ignore: not looked for (docs/transfer.md)"}
  lips: {default: actor, help: "warper: actor: the inner lips open as far as the actor's and close where they close; paper: the shape transfer's gap (docs/transfer.md)"}
  eyelids: {default: actor, help: "warper: actor: the eyes shut where the actor's shut, with the actor's lash line; paper: the shape transfer's lids (docs/transfer.md)"}
  irises: {default: actor, help: "warper: actor: the user's irises moved along each eye to where the actor's look; paper: where the selected frames' look (docs/transfer.md)"}
  align: {default: flow, help: "warper: flow: the mixed source frames moved along their optical flow onto the layout their weights average to, so a feature the landmarks do not pin is not drawn twice (not in the paper); landmarks: mixed as warped (paper)"}
  blend: {default: poisson, help: "blender: poisson (the paper's Poisson blend) or multiband (the user's face moved to the actor's skin colours, then a Laplacian-pyramid blend; docs/transfer.md)"}
  shading: {default: 0.5, help: "blender: the user's coarse shading, a low-pass of this many inter-ocular distances, is exchanged for the actor's; 0 = the user's own (the paper)"}
  sockets: {default: 0.5, help: "blender: this share of the user's finer shading around the eyes is exchanged for the actor's, so that dark sockets and rings do not come along whole; 0 = the user's own (not in the paper)"}
  detail: {default: 1.0, help: "blender: this share of the fine detail the user's face lacks against the actor's is given back (its own detail sharpened, then the actor's grain), so that a softer video does not read as waxy; 0 = the user's as it is (not in the paper)"}
  highlights: {default: 1.0, help: "blender: this share of what the result's skin is brighter than the actor's skin around it allows is taken away, so that the user's lit cheeks or a shiny nose do not come out whiter than the actor's light gives; 0 = the Poisson solve's as it is (not in the paper)"}
nodes:
  tgt: {type: decoder, location: "${target}"}
  track: {type: tracker, person: "${person}", min_confidence: "${min_confidence}", detect_width: "${detect_width}"}
  feat: {type: features, source: "${source}"}
  cluster: {type: clusterer, window: "${window}"}
  match: {type: matcher, source: "${source}"}
  warp: {type: warper, source: "${source}", seam: "${seam}", glasses: "${glasses}", lips: "${lips}", eyelids: "${eyelids}", irises: "${irises}", align: "${align}"}
  split: {type: tee}
  actor: {type: identity}
  chosen: {type: sourceview, source: "${source}"}
  blend: {type: blender, blend: "${blend}", shading: "${shading}", sockets: "${sockets}", detail: "${detail}", highlights: "${highlights}"}
  side: {type: sidebyside}
  enc: {type: encoder, location: "${output}", audio: false, synthetic: true}
links:
  - tgt -> track -> feat -> cluster -> match -> warp -> split
  - split -> actor -> side.sink_0
  - split -> chosen -> side.sink_1
  - split -> blend -> side.sink_2
  - side -> enc
