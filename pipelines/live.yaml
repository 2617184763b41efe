# live.yaml: near-live reenactment of a camera (or a file played at its native rate).
#
#   streamreen run pipelines/camera-source-db.yaml db=USER.srcdb          (once: record the user)
#   streamreen run pipelines/live.yaml db=USER.srcdb [max_latency=500ms] [device=/dev/video0]
#   streamreen run pipelines/live-file.yaml db=USER.srcdb input=clip.mp4   (a file, paced like a camera)
#   streamreen run pipelines/live.yaml db=USER.srcdb width=1280 height=720   (detected at 640 px wide)
#   watch: ffplay udp://127.0.0.1:5000
#   streamreen run pipelines/live.yaml db=USER.srcdb record=run1   (then: streamreen replay run1, offline)
#   streamreen run pipelines/vcam.yaml db=USER.srcdb               (to a virtual camera for video calls)
#
# The load-time check refuses a budget the windows cannot fit: clusterer window (10 frames)
# plus warper wait (4, and frame t + 1) at 30 fps is 500 ms of declared lookahead; at 25 fps
# it is 600 ms, so pass max_latency=600ms or a smaller window.
description: Reenact a live camera with the user's face; stream the result over UDP and record it.
max_latency: "${max_latency}"
record: "${record}"
params:
  kappa: {default: 1.0, help: "weight of the expression distance in the matching (not in the paper; 0 = the paper's metric)"}
  regions: {default: whole, help: "one source frame per cluster for the whole face (live default: split costs a second selection and warp, which 2 cores cannot afford at 30 fps; docs/live.md), or split: one for the eyes and brows, one for the mouth (not in the paper; docs/matching.md)"}
  gaze: {default: 0.5, help: "weight of the iris-position distance in the eyes' selection (not in the paper; 0 = none)"}
  mouth: {default: actor, help: "actor: the actor's own teeth and tongue inside the user's lips, as the actor's mouth moves (not in the paper; a blind review preferred it on every pair where it saw a difference, docs/results.md); user: the selected source frame's mouth interior"}
  dissolve: {default: 5, help: "frames over which a change of selection is spread at least (1 = the paper's interpolation)"}
  db: {help: "the user's source database (.srcdb), from source-db.yaml or camera-source-db.yaml"}
  device: {default: "", help: "camera device; empty for the system default"}
  width: {default: 640, help: "camera width requested"}
  height: {default: 480, help: "camera height requested"}
  max_latency: {default: 500ms, help: "latency budget from capture to output"}
  window: {default: 6, help: "clustering lookahead window in frames (200 ms at 30 fps; docs/live.md)"}
  detect_scale: {default: 1.0, help: "image scale for face detection, at most; a face needs about 80 px at that scale, or costs a second, full-size try"}
  detect_width: {default: 640, help: "frames wider than this are scaled down to it for face detection (1280x720: half size); 0 = no limit"}
  wait: {default: 2, help: "frames the warper waits for the next cluster's selection"}
  port: {default: 5000, help: UDP port on 127.0.0.1 for viewing}
  output: {default: live.mp4, help: the recording}
  report: {default: "", help: "also write the clusters and selections as JSON here"}
  record: {default: "", help: "a new folder to record the run into (the frames that arrived, every drop), for streamreen replay"}
  watermark: {default: false, help: "draw a small visible 'reenacted' mark on the output, for sharing"}
  person: {default: largest, help: "whose face to reenact: largest, central, or a picture (.jpg, .png) of the person: only they are reenacted, across cuts"}
  min_confidence: {default: 0.3, help: "tracker: below this fit confidence the face detector is asked again (the face is given up only when it finds none)"}
  seam: {default: paper, help: "warper: the replaced region: paper (the user's feature hull within the actor's; the live default, as skin costs about 45 ms a frame more than 2 cores have at 30 fps; docs/live.md) or skin (every feature of both faces, bounded in skin; docs/transfer.md)"}
  glasses: {default: auto, help: "warper, seam=skin: auto keeps the actor's glasses rims on top of the new face where the faces of a track are found to wear them; keep: on every frame; ignore: not looked for (docs/transfer.md)"}
  lips: {default: actor, help: "warper: actor: the inner lips open as far as the actor's and close where they close; paper: the shape transfer's gap (docs/transfer.md)"}
  eyelids: {default: actor, help: "warper: actor: the eyes shut where the actor's shut, with the actor's lash line; paper: the shape transfer's lids (docs/transfer.md)"}
  irises: {default: actor, help: "warper: actor: the user's irises moved along each eye to where the actor's look; paper: where the selected frames' look (docs/transfer.md)"}
  align: {default: landmarks, help: "warper: landmarks: the mixed source frames as warped (paper; live default: the flow costs the warper about 5 ms a frame); flow: each moved along its optical flow onto the layout their weights average to, so a feature the landmarks do not pin is not drawn twice"}
  blend: {default: poisson, help: "blender: poisson (the paper's Poisson blend) or multiband (the user's face moved to the actor's skin colours, then a Laplacian-pyramid blend; docs/transfer.md)"}
  shading: {default: 0.5, help: "blender: the user's coarse shading, a low-pass of this many inter-ocular distances, is exchanged for the actor's; 0 = the user's own (the paper)"}
  sockets: {default: 0.5, help: "blender: this share of the user's finer shading around the eyes is exchanged for the actor's, so that dark sockets and rings do not come along whole; 0 = the user's own (not in the paper)"}
  detail: {default: 1.0, help: "blender: this share of the fine detail the user's face lacks against the actor's is given back (its own detail sharpened, then the actor's grain), so that a softer video does not read as waxy; 0 = the user's as it is (not in the paper)"}
  highlights: {default: 1.0, help: "blender: this share of what the result's skin is brighter than the actor's skin around it allows is taken away, so that the user's lit cheeks or a shiny nose do not come out whiter than the actor's light gives; 0 = the Poisson solve's as it is (not in the paper)"}
nodes:
  cam: {type: webcam, device: "${device}", width: "${width}", height: "${height}"}
  track: {type: tracker, mode: causal, detect_scale: "${detect_scale}", detect_width: "${detect_width}", person: "${person}", min_confidence: "${min_confidence}"}
  feat: {type: features, db: "${db}"}
  cluster: {type: clusterer, window: "${window}"}
  match: {type: matcher, db: "${db}", report: "${report}", kappa: "${kappa}", regions: "${regions}", gaze: "${gaze}"}
  warp: {type: warper, db: "${db}", wait: "${wait}", mouth: "${mouth}", dissolve: "${dissolve}", seam: "${seam}", glasses: "${glasses}", lips: "${lips}", eyelids: "${eyelids}", irises: "${irises}", align: "${align}"}
  blend: {type: blender, blend: "${blend}", shading: "${shading}", sockets: "${sockets}", detail: "${detail}", highlights: "${highlights}"}
  split: {type: tee}
  view: {type: udpsink, port: "${port}", synthetic: true, watermark: "${watermark}"}
  rec: {type: encoder, location: "${output}", synthetic: true, watermark: "${watermark}"}
links:
  - cam -> track -> feat -> cluster -> match -> warp -> blend -> split
  - split -> view
  - split -> rec
