# self-reenact.yaml: a clip reenacted with itself as the source: the paper's validation case.
#
#   streamreen run pipelines/self-reenact.yaml video=CLIP.mp4 output=OUT.mp4 report=REPORT.json
#   streamreen eval --source CLIP.mp4 --target CLIP.mp4 --output OUT.mp4 --report REPORT.json
#
# A mismatch is a cluster whose selected source frame lies outside the cluster.
description: Reenact a video with itself as the source (validation); writes the matcher's report.
params:
  kappa: {default: 1.0, help: "weight of the expression distance in the matching (not in the paper; 0 = the paper's metric)"}
  video: {help: "the clip, both source and target"}
  output: {help: the reenacted video to write}
  report: {help: the JSON report of clusters and selections}
  window: {default: 0, help: "clustering window in frames; 0 = offline: the whole video, or windows of 2 GiB of pictures if it is longer"}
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
  tgt: {type: decoder, location: "${video}"}
  track: {type: tracker}
  feat: {type: features, source: "${video}"}
  cluster: {type: clusterer, window: "${window}"}
  match: {type: matcher, source: "${video}", report: "${report}", kappa: "${kappa}"}
  warp: {type: warper, source: "${video}", seam: "${seam}", glasses: "${glasses}", lips: "${lips}", eyelids: "${eyelids}", irises: "${irises}", align: "${align}"}
  blend: {type: blender, blend: "${blend}", shading: "${shading}", sockets: "${sockets}", detail: "${detail}", highlights: "${highlights}"}
  enc: {type: encoder, location: "${output}", synthetic: true}
links:
  - tgt -> track -> feat -> cluster -> match -> warp -> blend -> enc
