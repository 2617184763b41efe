"""streamreen_face: automatic face reenactment (Garrido et al., CVPR 2014) as streamreen nodes.

Laid out by stage, in the order the data flows: ``track`` (landmarks), ``srcdb`` (the
user's source database), ``match`` (clustering and frame selection), ``transfer`` (shape
and appearance transfer, compositing). Each stage holds pure algorithm modules and a
``nodes`` module of thin adapters between frames and those functions; landmark geometry
shared by all (``layout``, ``align``) sits at the top, and ``app`` holds the commands
(demo, eval, bench). Registered through the ``streamreen.nodes`` entry point like any
plugin.
"""

from __future__ import annotations

import os

import cv2

from streamreen import Registry

from .match.nodes import Clusterer, Features, Matcher
from .srcdb.nodes import SrcDb
from .track.draw import DrawLandmarks
from .track.nodes import Tracker
from .transfer.nodes import Blender, Warper
from .transfer.view import SourceView

NODES = (Tracker, DrawLandmarks, SrcDb, Features, Clusterer, Matcher, Warper, Blender, SourceView)

__all__ = ["NODES", "register"]


def register(registry: Registry) -> None:
    """Add every node of this plugin to ``registry``, and have OpenCV's functions run on one
    thread unless ``OPENCV_FOR_THREADS_NUM`` sets their number: the pipeline's node threads
    already share the cores, and OpenCV's own pool on top of them made a reenactment on two
    cores take 15% more CPU time and 7% more wall-clock time (benchmarks/NOTES.md, "OpenCV's
    threads under the node threads")."""
    if "OPENCV_FOR_THREADS_NUM" not in os.environ:
        cv2.setNumThreads(1)
    for node in NODES:
        registry.add(node, origin="streamreen_face")
