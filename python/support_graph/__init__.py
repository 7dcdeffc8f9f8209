"""support_graph: support relations and semantic scene graphs from RGB-D images.

The method of Liao, Yang, Ackermann and Rosenhahn, "On Support Relations and Semantic Scene
Graphs" (2017), on NumPy arrays and on datasets (NYUv2 labeled ``.mat``, the NYUv2 samples,
frame folders, generated rooms ``synth:SEED:COUNT``). The native part is the support-graph
Rust library; graphs convert to networkx and PyTorch Geometric.

    >>> import support_graph as sg
    >>> frames = sg.open("synth:1:3")
    >>> graph = frames[0].infer()
    >>> graph.to_networkx()
"""

from ._native import (
    CLASSES,
    COLOURS,
    SCENE_TYPES,
    VERSION,
    Dataset,
    Frame,
    Models,
    SceneGraph,
    eval,
    infer,
    load_models,
    open,
)
from ._convert import EDGE_TYPES, RELATIONS, SUPPORT_TYPES, VERTEX_KINDS

__version__ = VERSION

__all__ = [
    "CLASSES",
    "COLOURS",
    "EDGE_TYPES",
    "RELATIONS",
    "SCENE_TYPES",
    "SUPPORT_TYPES",
    "VERTEX_KINDS",
    "Dataset",
    "Frame",
    "Models",
    "SceneGraph",
    "eval",
    "infer",
    "load_models",
    "open",
]
