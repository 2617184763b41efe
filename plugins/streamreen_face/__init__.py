"""streamreen_face: automatic face reenactment (Garrido et al., CVPR 2014) as streamreen nodes.

Pure algorithm modules (``layout``, ``flow``, ``tracking``, ``correction``, ...) and thin
node adapters, registered through the ``streamreen.nodes`` entry point like any plugin.
"""

from __future__ import annotations

from streamreen import Registry

from .draw_node import DrawLandmarks
from .match_nodes import Clusterer, Features, Matcher, SrcDb
from .tracker_node import Tracker
from .transfer_nodes import Blender, Warper
from .view_node import SourceView

NODES = (Tracker, DrawLandmarks, SrcDb, Features, Clusterer, Matcher, Warper, Blender, SourceView)

__all__ = ["NODES", "register"]


def register(registry: Registry) -> None:
    """Add every node of this plugin to ``registry``."""
    for node in NODES:
        registry.add(node, origin="streamreen_face")
