# reenact.yaml: replace the actor's inner face in a target video with the user's face.
#
#   streamreen run pipelines/reenact.yaml source=USER.mp4 target=ACTOR.mp4 output=OUT.mp4 [report=REPORT.json]
#
# The user's source database is built on demand from source= (and cached), or given as db=.
# The target's audio is copied through in sync.
description: Automatic face reenactment (Garrido et al. 2014) of a target video with a source video's face.
params:
  source: {help: "the user's source video (a short recording going through expressions)"}
  target: {help: the actor's target video}
  output: {help: the reenacted video to write (.mp4)}
  report: {default: "", help: "also write the clusters and selections as JSON here"}
  db: {default: "", help: "source database; empty: built from the source on demand and cached"}
  window: {default: 0, help: "clustering window in frames; 0 = offline: the whole target, or windows of 2 GiB of pictures if it is longer"}
  kappa: {default: 1.0, help: "weight of the expression distance in the matching (not in the paper; 0 = the paper's metric)"}
  regions: {default: split, help: "one source frame per cluster for the whole face, or split: one for the eyes and brows, one for the mouth (not in the paper; docs/matching.md)"}
  gaze: {default: 0.5, help: "weight of the iris-position distance in the eyes' selection (not in the paper; 0 = none)"}
  mouth: {default: actor, help: "actor: the actor's own teeth and tongue inside the user's lips, as the actor's mouth moves (not in the paper; a blind review preferred it on every pair where it saw a difference, docs/results.md); user: the selected source frame's mouth interior"}
  dissolve: {default: 5, help: "frames over which a change of selection is spread at least (1 = the paper's interpolation)"}
  w_nr: {default: 0.65, help: "weight of the target shape against the source shapes (paper: 0.65; higher follows the actor's expression more, keeps less of the user's face: docs/results.md)"}
  crf: {default: 18, help: "H.264 quality of the output"}
  watermark: {default: false, help: "draw a small visible 'reenacted' mark on the output, for sharing"}
  person: {default: largest, help: "whose face to reenact: largest, central, or a picture (.jpg, .png) of the person: only they are reenacted, across cuts"}
  min_confidence: {default: 0.3, help: "tracker: below this fit confidence the face detector is asked again (the face is given up only when it finds none)"}
  detect_width: {default: 0, help: "tracker: frames wider than this are scaled down to it for face detection; 0 = no limit"}
  seam: {default: skin, help: "warper: the replaced region: skin (every feature of both faces, bounded in skin) or paper (the user's feature hull within the actor's; docs/transfer.md)"}
  glasses: {default: auto, help: "warper, seam=skin: auto keeps the actor's glasses rims on top of the new face where the faces of a track are found to wear them; keep: on every frame; ignore: not looked for (docs/transfer.md)"}
  lips: {default: actor, help: "warper: actor: the inner lips open as far as the actor's and close where they close; paper: the shape transfer's gap (docs/transfer.md)"}
  eyelids: {default: actor, help: "warper: actor: the eyes shut where the actor's shut, with the actor's lash line; paper: the shape transfer's lids (docs/transfer.md)"}
  align: {default: flow, help: "warper: flow: the mixed source frames moved along their optical flow onto the layout their weights average to, so a feature the landmarks do not pin is not drawn twice (not in the paper); landmarks: mixed as warped (paper)"}
  lower_lip: {default: colour, help: "warper: colour: each source frame's outer lower-lip landmarks moved to its lip's edge by colour, so a full lower lip is not carried onto the chin (not in the paper); landmarks: dlib's as tracked"}
  irises: {default: actor, help: "warper: actor: the user's irises moved along each eye to where the actor's look; paper: where the selected frames' look (docs/transfer.md)"}
  blend: {default: poisson, help: "blender: poisson (the paper's Poisson blend) or multiband (the user's face moved to the actor's skin colours, then a Laplacian-pyramid blend; docs/transfer.md)"}
  shading: {default: 0.5, help: "blender: the user's coarse shading, a low-pass of this many inter-ocular distances, is exchanged for the actor's; 0 = the user's own (the paper)"}
  sockets: {default: 0.5, help: "blender: this share of the user's finer shading around the eyes is exchanged for the actor's, so that dark sockets and rings do not come along whole; 0 = the user's own (not in the paper)"}
  detail: {default: 1.0, help: "blender: this share of the fine detail the user's face lacks against the actor's is given back (its own detail sharpened, then the actor's grain), so that a softer video does not read as waxy; 0 = the user's as it is (not in the paper)"}
  highlights: {default: 1.0, help: "blender: this share of what the result's skin is brighter than the actor's skin around it allows is taken away, so that the user's lit cheeks or a shiny nose do not come out whiter than the actor's light gives; 0 = the Poisson solve's as it is (not in the paper)"}
nodes:
  tgt: {type: decoder, location: "${target}"}
  track: {type: tracker, person: "${person}", min_confidence: "${min_confidence}", detect_width: "${detect_width}"}
  feat: {type: features, db: "${db}", source: "${source}"}
  cluster: {type: clusterer, window: "${window}"}
  match: {type: matcher, db: "${db}", source: "${source}", report: "${report}", kappa: "${kappa}", regions: "${regions}", gaze: "${gaze}"}
  warp: {type: warper, db: "${db}", source: "${source}", w_nr: "${w_nr}", mouth: "${mouth}", dissolve: "${dissolve}", seam: "${seam}", glasses: "${glasses}", lips: "${lips}", eyelids: "${eyelids}", irises: "${irises}", lower_lip: "${lower_lip}", align: "${align}"}
  blend: {type: blender, blend: "${blend}", shading: "${shading}", sockets: "${sockets}", detail: "${detail}", highlights: "${highlights}"}
  enc: {type: encoder, location: "${output}", crf: "${crf}", synthetic: true, watermark: "${watermark}"}
links:
  - tgt -> track -> feat -> cluster -> match -> warp -> blend -> enc
