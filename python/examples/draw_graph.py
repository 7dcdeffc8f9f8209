"""Infers the scene graph of a frame and draws it with networkx.

    python python/examples/draw_graph.py ../shared/nyuv2 0 graph.png

The dataset is anything support_graph.open takes (the NYUv2 samples, a NYUv2 labeled .mat,
frame folders, synth:SEED:COUNT). Drawing needs matplotlib; without it the edges are printed.
"""

import sys

import networkx as nx

import support_graph as sg

path = sys.argv[1] if len(sys.argv) > 1 else "synth:1:1"
index = int(sys.argv[2]) if len(sys.argv) > 2 else 0
out = sys.argv[3] if len(sys.argv) > 3 else "graph.png"

frame = sg.open(path)[index]
print(f"{frame.name}: {frame.rgb.shape[1]}x{frame.rgb.shape[0]}, scene {frame.scene_type}")
graph = frame.infer()  # regions from the labels, classes inferred (the paper's protocol)
print(graph)
for flag in graph.flags:
    print("flag:", flag)
g = graph.to_networkx()
supports = nx.DiGraph((u, v) for u, v, d in g.edges(data=True) if d["support"])
for u, v in supports.edges:
    print(f"{g.nodes[u]['class']} supports {g.nodes[v]['class']} ({g.edges[u, v]['support']})")
truth = frame.truth()
if truth is not None:
    print(f"support accuracy against the annotation: {sg.eval(graph, truth)['support_accuracy']:.3f}")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)
pos = nx.spring_layout(supports, seed=1)
nx.draw_networkx(supports, pos, labels={v: g.nodes[v]["class"] for v in supports}, font_size=7)
plt.axis("off")
plt.savefig(out, dpi=150, bbox_inches="tight")
print("drew", out)
