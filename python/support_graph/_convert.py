"""SceneGraph -> networkx and PyTorch Geometric, on top of the native graph's lists."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._native import CLASSES

# The graph file's names, in the order of their codes in `to_pyg`'s arrays.
SUPPORT_TYPES = ("below", "behind")
RELATIONS = ("above", "under", "behind", "in_front_of", "left_of", "right_of")
# edge_type: 0 and 1 the support types (supporter -> supported), then the relations
# (subject -> object).
EDGE_TYPES = tuple(f"supported from {t}" for t in SUPPORT_TYPES) + RELATIONS
VERTEX_KINDS = ("root", "floor", "wall", "ceiling", "hidden", "object")
# Columns of `x`: the vertex kind one-hot, the 3D box (room frame, metres) and whether the
# vertex has one.
FEATURES = tuple(f"kind={k}" for k in VERTEX_KINDS) + (
    "box_min_x",
    "box_min_y",
    "box_min_z",
    "box_max_x",
    "box_max_y",
    "box_max_z",
    "has_box",
)


def to_networkx(graph: Any) -> Any:
    """A networkx DiGraph of a SceneGraph (see SceneGraph.to_networkx)."""
    import networkx as nx  # type: ignore[import-untyped]

    g = nx.DiGraph(
        frame=graph.frame, scene_type=graph.scene_type, provenance=graph.provenance
    )
    for v in graph.vertices:
        attrs = dict(v)
        g.add_node(attrs.pop("id"), **attrs)
    for e in graph.supports:
        g.add_edge(
            e["supporter"],
            e["supported"],
            support=e["type"],
            structural=e.get("structural", False),
            relations=[],
        )
    for r in graph.relations:
        s, o = r["subject"], r["object"]
        if not g.has_edge(s, o):
            g.add_edge(s, o, support=None, structural=False, relations=[])
        g.edges[s, o]["relations"].append(r["relation"])
    return g


def pyg_arrays(graph: Any) -> dict[str, Any]:
    """The NumPy arrays of SceneGraph.to_pyg(data=False)."""
    vertices = graph.vertices
    n = len(vertices)
    src, dst, kind = [], [], []
    for e in graph.supports:
        src.append(e["supporter"])
        dst.append(e["supported"])
        kind.append(SUPPORT_TYPES.index(e["type"]))
    for r in graph.relations:
        src.append(r["subject"])
        dst.append(r["object"])
        kind.append(len(SUPPORT_TYPES) + RELATIONS.index(r["relation"]))
    x = np.zeros((n, len(FEATURES)), dtype=np.float32)
    node_class = np.zeros(n, dtype=np.int64)
    node_kind = np.zeros(n, dtype=np.int64)
    index = {c: k for k, c in enumerate(CLASSES)}
    for k, v in enumerate(vertices):
        node_kind[k] = VERTEX_KINDS.index(v["kind"])
        x[k, node_kind[k]] = 1.0
        # The root's class is the scene type and a hidden support's "hidden": 0 for both.
        node_class[k] = index.get(v["class"], 0) if v["kind"] not in ("root", "hidden") else 0
        if "box_min" in v and "box_max" in v:
            x[k, 6:9] = v["box_min"]
            x[k, 9:12] = v["box_max"]
            x[k, 12] = 1.0
    return {
        "edge_index": np.array([src, dst], dtype=np.int64).reshape(2, -1),
        "edge_type": np.array(kind, dtype=np.int64),
        "x": x,
        "node_class": node_class,
        "node_kind": node_kind,
        "num_nodes": n,
        "scene_type": graph.scene_type,
    }


def to_pyg(graph: Any, data: bool | None = None) -> Any:
    """PyTorch Geometric data of a SceneGraph (see SceneGraph.to_pyg)."""
    arrays = pyg_arrays(graph)
    if data is False:
        return arrays
    try:
        import torch  # type: ignore[import-not-found]
        from torch_geometric.data import Data  # type: ignore[import-not-found]
    except ImportError:
        if data:
            raise
        return arrays
    return Data(
        x=torch.from_numpy(arrays["x"]),
        edge_index=torch.from_numpy(arrays["edge_index"]),
        edge_type=torch.from_numpy(arrays["edge_type"]),
        y=torch.from_numpy(arrays["node_class"]),
        node_kind=torch.from_numpy(arrays["node_kind"]),
        num_nodes=arrays["num_nodes"],
        scene_type=arrays["scene_type"],
    )
