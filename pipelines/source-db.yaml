# source-db.yaml: build the source database of a user from a short video (or the webcam).
#
#   streamreen run pipelines/source-db.yaml source=USER.mp4 db=USER.srcdb
#   streamreen run pipelines/camera-source-db.yaml db=USER.srcdb          (from the webcam)
#
# Record about 10 s of the user going through expressions, starting at rest: the first
# frame with a face is the reference shape unless reference=N says otherwise.
description: Track a source video of the user and store what matching and face transfer need.
params:
  source: {help: the user's source video}
  db: {help: the source database file to write (.srcdb)}
  reference: {default: 0, help: "source frame of the reference shape (the user at rest)"}
nodes:
  src: {type: decoder, location: "${source}"}
  track: {type: tracker}
  store: {type: srcdb, location: "${db}", reference: "${reference}"}
links:
  - src -> track -> store
