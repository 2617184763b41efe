# vcam.yaml: near-live reenactment of the webcam to a virtual camera for video calls, with a preview page.
#
#   sudo modprobe v4l2loopback devices=1 exclusive_caps=1 card_label=streamreen   (Linux, once; elsewhere OBS's camera)
#   streamreen run pipelines/vcam.yaml db=USER.srcdb [vcam=/dev/video2] [device=/dev/video0] [preview_port=8080]
#   then pick the camera "streamreen" in the call app, and open http://127.0.0.1:8080/ for the preview
#
# The same reenactment as live.yaml; the output goes to the virtual camera and to the preview
# page (the result beside the camera's picture), and is recorded.
description: Reenact the webcam with the user's face into a virtual camera that video-call apps can pick; preview page on 127.0.0.1.
max_latency: "${max_latency}"
record: "${record}"
params:
  kappa: {default: 1.0, help: "weight of the expression distance in the matching (not in the paper; 0 = the paper's metric)"}
  db: {help: "the user's source database (.srcdb), from source-db.yaml or camera-source-db.yaml"}
  device: {default: "", help: "camera device; empty for the system default"}
  width: {default: 640, help: "camera width requested"}
  height: {default: 480, help: "camera height requested"}
  vcam: {default: "", help: "the virtual camera: /dev/videoN of a v4l2loopback device, 'OBS Virtual Camera' elsewhere; empty: the first one found"}
  preview_port: {default: 8080, help: "port of the preview page on 127.0.0.1"}
  max_latency: {default: 500ms, help: "latency budget from capture to output"}
  regions: {default: whole, help: "one source frame per cluster for the whole face (live default: split costs a second selection and warp, which 2 cores cannot afford at 30 fps; docs/live.md), or split: one for the eyes and brows, one for the mouth (not in the paper; docs/matching.md)"}
  window: {default: 6, help: "clustering lookahead window in frames (200 ms at 30 fps; docs/live.md)"}
  detect_width: {default: 640, help: "frames wider than this are scaled down to it for face detection (1280x720: half size); 0 = no limit"}
  wait: {default: 2, help: "frames the warper waits for the next cluster's selection"}
  output: {default: vcam.mp4, help: the recording}
  record: {default: "", help: "a new folder to record the run into (the frames that arrived, every drop), for streamreen replay"}
  watermark: {default: false, help: "draw a small visible 'reenacted' mark on the output, for sharing"}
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
  track: {type: tracker, mode: causal, detect_width: "${detect_width}"}
  feat: {type: features, db: "${db}"}
  cluster: {type: clusterer, window: "${window}"}
  match: {type: matcher, db: "${db}", kappa: "${kappa}", regions: "${regions}"}
  warp: {type: warper, db: "${db}", wait: "${wait}", seam: "${seam}", glasses: "${glasses}", lips: "${lips}", eyelids: "${eyelids}", irises: "${irises}", align: "${align}"}
  split: {type: tee}
  actor: {type: identity}
  blend: {type: blender, blend: "${blend}", shading: "${shading}", sockets: "${sockets}", detail: "${detail}", highlights: "${highlights}"}
  out: {type: tee}
  call: {type: vcamsink, device: "${vcam}", watermark: "${watermark}"}
  rec: {type: encoder, location: "${output}", synthetic: true, watermark: "${watermark}"}
  side: {type: sidebyside}
  view: {type: webview, port: "${preview_port}"}
links:
  - cam -> track -> feat -> cluster -> match -> warp -> split
  - split -> blend -> out
  - out -> call
  - out -> rec
  - {from: out, to: side.sink_0, policy: drop-oldest, size: 2}
  - {from: split, to: actor, policy: drop-oldest, size: 2}
  - actor -> side.sink_1
  - side -> view
