"""Times support_graph on a dataset's frames, one at a time, as `support-graph infer
--threads 1` does: load, then the whole method (geometry, regions, inference, graph).

    python python/examples/time_infer.py ../shared/nyuv2 [ROUNDS]
"""

import statistics
import sys
import time

import support_graph as sg

path = sys.argv[1] if len(sys.argv) > 1 else "../shared/nyuv2"
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
d = sg.open(path)
models = sg.load_models()  # parsed once, as the command line does
d[0].infer(models=models)  # warm up
runs, infers, arrays = [], [], []
for _ in range(rounds):
    total = 0.0
    for k in range(len(d)):
        t = time.perf_counter()
        frame = d[k]
        t1 = time.perf_counter()
        frame.infer(models=models)
        t2 = time.perf_counter()
        total += t2 - t
        infers.append(t2 - t1)
        t = time.perf_counter()
        sg.infer(frame.rgb, frame.depth, frame.intrinsics, labels=frame.labels, models=models)
        arrays.append(time.perf_counter() - t)
    runs.append(total / len(d))
print(
    f"{len(d)} frames x {rounds}: load + infer {statistics.median(runs) * 1e3:.1f} ms a frame "
    f"(median of {rounds} rounds; best {min(runs) * 1e3:.1f}), "
    f"Frame.infer alone {statistics.median(infers) * 1e3:.1f} ms, "
    f"support_graph.infer on the arrays {statistics.median(arrays) * 1e3:.1f} ms (median frame)"
)
