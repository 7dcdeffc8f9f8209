"""Tests of the Python package: the same graphs as the command line, conversions, errors.

The command line binary is $SUPPORT_GRAPH_BIN (cargo test's tests/python.rs sets it), else
the repository's target/{debug,release}/support-graph.
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import support_graph as sg

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATASET = "synth:5:1"


def cli_binary():
    env = os.environ.get("SUPPORT_GRAPH_BIN")
    if env:
        return pathlib.Path(env)
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "support-graph"
        if p.exists():
            return p
    pytest.skip("no support-graph binary: set SUPPORT_GRAPH_BIN or run cargo build")


def cli(*args):
    out = subprocess.run(
        [str(cli_binary()), *map(str, args)], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="module")
def frame():
    return sg.open(DATASET)[0]


@pytest.fixture(scope="module")
def graph(frame):
    return frame.infer()


def only(folder, pattern="*.graph.json"):
    files = sorted(pathlib.Path(folder).glob(pattern))
    assert len(files) == 1, files
    return files[0]


def test_dataset_and_frame_arrays(frame):
    d = sg.open(DATASET)
    assert len(d) == 1
    assert d[-1].name == d[0].name == d.names[0]
    with pytest.raises(IndexError):
        d[1]
    assert [f.name for f in d] == d.names
    h, w = frame.rgb.shape[:2]
    assert frame.rgb.dtype == np.uint8 and frame.rgb.shape == (h, w, 3)
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (h, w)
    assert frame.labels.dtype == np.uint16 and frame.labels.shape == (h, w)
    assert frame.instances.shape == (h, w)
    # The arrays are the frame's own memory: the same buffer each time, no copy.
    assert frame.rgb.ctypes.data == frame.rgb.ctypes.data
    assert set(frame.intrinsics) == {"fx", "fy", "cx", "cy"}
    assert frame.scene_type in sg.SCENE_TYPES
    assert int(frame.labels.max()) < len(sg.CLASSES)


def test_inference_equals_the_command_line_byte_for_byte(tmp_path, frame, graph):
    cli("infer", DATASET, "--out", tmp_path / "out", "--truth-out", tmp_path / "truth")
    assert graph.to_json() == only(tmp_path / "out").read_text()
    truth = frame.truth()
    assert truth is not None
    assert truth.to_json() == only(tmp_path / "truth").read_text()


@pytest.mark.parametrize("regions", ["automatic", "detections"])
def test_other_regions_equal_the_command_line(tmp_path, frame, regions):
    cli("infer", DATASET, "--regions", regions, "--out", tmp_path)
    g = frame.infer(regions=regions)
    assert g.to_json() == only(tmp_path).read_text()
    if regions == "detections":
        # The simulated detector reads the ground truth: the graph says so.
        assert "oracle" in g.provenance and any("oracle" in f for f in g.flags)


def test_infer_on_arrays_is_frame_infer(frame, graph):
    instances = frame.instances if not frame.instances_derived else None
    g = sg.infer(
        frame.rgb, frame.depth, frame.intrinsics, labels=frame.labels, instances=instances
    )
    assert g.frame["dataset"] == "arrays"
    assert g.vertices == graph.vertices
    assert g.supports == graph.supports
    assert g.relations == graph.relations
    # The camera as a tuple and as a matrix.
    i = frame.intrinsics
    k = np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1]])
    for camera in [(i["fx"], i["fy"], i["cx"], i["cy"]), k]:
        g2 = sg.infer(
            frame.rgb, frame.depth, camera, labels=frame.labels, instances=instances
        )
        assert g2.supports == g.supports


def test_json_round_trip(tmp_path, graph):
    again = sg.SceneGraph.from_json(graph.to_json())
    assert again == graph
    assert again.to_json() == graph.to_json()
    path = tmp_path / "g.graph.json"
    graph.write(path)
    assert path.read_text() == graph.to_json()
    assert sg.SceneGraph.read(path) == graph
    with pytest.raises(ValueError, match="format"):
        sg.SceneGraph.from_json('{"format": "other"}')


def test_adjacency_is_the_files(graph):
    stored = json.loads(graph.to_json())["adjacency"]
    a = graph.adjacency
    assert a.dtype == np.uint8 and a.shape == (len(graph), len(graph))
    assert a.tolist() == stored["rows"]
    assert graph.labels == stored["labels"]


def test_networkx(graph):
    nx = pytest.importorskip("networkx")
    g = graph.to_networkx()
    assert isinstance(g, nx.DiGraph)
    assert g.number_of_nodes() == len(graph.vertices)
    for v in graph.vertices:
        assert g.nodes[v["id"]]["class"] == v["class"]
        assert g.nodes[v["id"]]["kind"] == v["kind"]
    for e in graph.supports:
        assert g.edges[e["supporter"], e["supported"]]["support"] == e["type"]
    for r in graph.relations:
        assert r["relation"] in g.edges[r["subject"], r["object"]]["relations"]
    assert sum(d["support"] is not None for _, _, d in g.edges(data=True)) == len(
        graph.supports
    )


def test_pyg_arrays(graph):
    a = graph.to_pyg(data=False)
    n, e = len(graph.vertices), len(graph.supports) + len(graph.relations)
    assert a["edge_index"].dtype == np.int64 and a["edge_index"].shape == (2, e)
    assert a["edge_type"].shape == (e,)
    assert a["x"].dtype == np.float32 and a["x"].shape[0] == n
    assert a["node_class"].shape == (n,) and a["num_nodes"] == n
    s = len(graph.supports)
    for k, edge in enumerate(graph.supports):
        assert a["edge_index"][:, k].tolist() == [edge["supporter"], edge["supported"]]
        assert sg.EDGE_TYPES[a["edge_type"][k]] == f"supported from {edge['type']}"
    for k, r in enumerate(graph.relations):
        assert sg.EDGE_TYPES[a["edge_type"][s + k]] == r["relation"]
    for k, v in enumerate(graph.vertices):
        if v["kind"] == "object":
            assert sg.CLASSES[a["node_class"][k]] == v["class"]


def test_eval_is_the_command_lines(tmp_path, frame, graph):
    truth = frame.truth()
    r = sg.eval(graph, truth)
    assert 0.0 <= r["support_accuracy"] <= 1.0
    assert {"cheeger", "spectral", "naive", "edit_distance"} <= set(r)
    (tmp_path / "p").mkdir()
    (tmp_path / "g").mkdir()
    graph.write(tmp_path / "p" / "a.graph.json")
    truth.write(tmp_path / "g" / "a.graph.json")
    cli("eval", "--pred", tmp_path / "p", "--gt", tmp_path / "g", "--json", tmp_path / "r.json")
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["support"] == r["support"]
    assert report["cheeger"][0] == r["cheeger"]
    assert report["spectral"][0] == r["spectral"]
    assert report["naive"][0] == r["naive"]
    many = sg.eval([graph, graph], [truth, truth])
    assert many["support_accuracy"] == r["support_accuracy"]
    assert len(many["frames"]) == 2


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: {**a, "rgb": a["rgb"].astype(np.float32)}, "rgb: expected uint8"),
        (lambda a: {**a, "rgb": a["rgb"][:, :, 0]}, "rgb: expected uint8"),
        (lambda a: {**a, "rgb": a["rgb"].tolist()}, "rgb: expected a NumPy array"),
        (lambda a: {**a, "depth": np.nan_to_num(a["depth"]).astype(np.uint16)}, "depth: expected float32"),
        (lambda a: {**a, "depth": a["depth"][:-1]}, "depth: shape"),
        (lambda a: {**a, "labels": a["labels"].astype(np.int32)}, "labels: expected uint16"),
        (lambda a: {**a, "labels": a["labels"].T.copy()}, "labels: shape"),
        (lambda a: {**a, "intrinsics": (1.0, 2.0)}, "intrinsics"),
        (lambda a: {**a, "labels": np.full_like(a["labels"], 9999)}, "label value 9999"),
    ],
)
def test_wrong_arrays_are_value_errors(frame, change, message):
    a = change(
        {
            "rgb": frame.rgb,
            "depth": frame.depth,
            "intrinsics": frame.intrinsics,
            "labels": frame.labels,
        }
    )
    with pytest.raises(ValueError, match=message):
        sg.infer(a["rgb"], a["depth"], a["intrinsics"], labels=a["labels"])


def test_wrong_options_are_value_errors(frame):
    with pytest.raises(ValueError, match="classes"):
        frame.infer(classes="oracle")
    with pytest.raises(ValueError, match="no true class"):
        frame.infer(classes="given", regions="automatic")


def test_missing_files_are_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing-here"):
        sg.open(tmp_path / "nothing-here")
    with pytest.raises(FileNotFoundError):
        sg.SceneGraph.read(tmp_path / "nothing.graph.json")
    with pytest.raises(FileNotFoundError):
        sg.load_models(tmp_path / "no-models")
    with pytest.raises(FileNotFoundError):
        sg.open(DATASET)[0].infer(regions=tmp_path / "no-detections.json")


def test_shared_nyuv2_samples():
    shared = ROOT.parent / "shared" / "nyuv2"
    if not shared.is_dir():
        pytest.skip(f"{shared} is not there")
    d = sg.open(shared)
    assert len(d) == 8
    f = d[0]
    assert f.rgb.shape == (480, 640, 3)
    assert np.isnan(f.depth).any() or (f.depth > 0).all()


def test_arrays_without_labels_take_automatic_regions(frame):
    g = sg.infer(frame.rgb, frame.depth, frame.intrinsics)
    auto = frame.infer(regions="automatic")
    assert g.vertices == auto.vertices and g.supports == auto.supports
    with pytest.raises(ValueError, match="no labels for the simulated detector"):
        sg.infer(frame.rgb, frame.depth, frame.intrinsics, regions="detections")


def test_the_gil_is_released_while_the_method_runs(frame):
    import threading
    import time

    done = threading.Event()
    ticks = 0

    def work():
        frame.infer()
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.0005)
    t.join()
    # Holding the GIL, the inference would let this thread run once or twice at most.
    assert ticks > 5
